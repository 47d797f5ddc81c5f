"""The packets of a run on the lossy network, replayed from the broadcast log."""
from __future__ import annotations

import numpy as np

from ..coordination.config import Ideal
from ..coordination.network import burst_key, packet_fate
from ..simulation import Run

COLUMNS = ("sender", "receiver", "count", "t_sent", "lost", "delay", "arrival", "discarded")


def packet_log(run: Run) -> np.ndarray:
    """One row per packet and link, columns COLUMNS: every packet a UAV sent, whether the
    link lost it, its delay and arrival time, and whether the receiver discarded it for
    holding a newer one. The fates come from the network's own `fate`, so they are the
    ones the run used."""
    scenario = run.scenario
    graph = scenario.graph()
    net = scenario.network
    rows = []
    for i in range(1, graph.n + 1):
        for j in graph.neighbours(i):
            sent = run.broadcasts[j - 1]
            chain, newest, link = 0, 0, []
            for count, (t_k, _) in enumerate(sent, start=1):
                if isinstance(net, Ideal):
                    lost, delay = False, 0.0
                else:
                    lost, delay, chain = packet_fate(net.seed, net.loss, net.delay, net.jitter,
                                                     burst_key(net.burst), j, i, count, chain)
                link.append([j, i, count, t_k, float(lost), delay,
                             np.inf if lost else t_k + delay, 0.0])
            for row in sorted(link, key=lambda r: r[6]):
                if row[4] == 0.0:
                    row[7] = float(row[2] < newest)
                    newest = max(newest, row[2])
            rows += link
    return np.array(rows, dtype=float).reshape(-1, len(COLUMNS))


def packet_summary(run: Run) -> dict:
    log = packet_log(run)
    delivered = log[log[:, 4] == 0]
    return {"sent": int(len(log)), "lost": int(log[:, 4].sum()),
            "discarded_as_older": int(delivered[:, 7].sum()),
            "mean_delay_s": float(delivered[:, 5].mean()) if len(delivered) else None}
