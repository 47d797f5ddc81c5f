"""Onboard runs (one process per UAV, packets over LCM in real time) against the simulated
run of the same scenario, which is the reference: broadcast counts within one, broadcast
times within the latency and scheduling delays the onboard run itself measured."""
import json
import math
import os
import signal
import subprocess
import sys
import time
import uuid

import lcm
import numpy as np
import pytest

from stcpf_drake import load_scenario
from stcpf_drake.cli import EXIT_BAD_INPUT, main
from stcpf_drake.onboard.launch import launch
from stcpf_drake.onboard.process import Link
from stcpf_drake.onboard.radio import VERDICTS
from stcpf_drake.onboard.stcpf_packet_t import stcpf_packet_t
from stcpf_drake.onboard.wire import DROP_REASONS, Heard, Wire
from stcpf_drake.simulation import simulate

URL = "udpm://239.255.76.67:7667?ttl=0"     # multicast that stays on this host
RATE = 5.0
DURATION = 10.0     # s of mission: the three UAVs have started and broadcast several times
KEY = b"0123456789abcdef0123456789abcdef"


def channel() -> str:
    return f"STCPF_TEST_{uuid.uuid4().hex[:12]}"


def reference(**overrides):
    """The simulated run of paper_simulation with `overrides` (dotted keys)."""
    values = {"duration": str(DURATION)} | {k: str(v) for k, v in overrides.items()}
    return simulate(load_scenario("paper_simulation", overrides=values))


def tolerance(onboard: dict) -> float:
    """How far (mission s) an onboard broadcast may lie from the simulated one: the
    longest a sender took from t_k to publishing (its scheduling) plus the longest a
    packet took from its publication to the receiver's inbox (the network's latency and
    the receiver's scheduling)."""
    return onboard["publication_lag_s"]["max"] + onboard["entry_delay_s"]["max"]


def assert_same_broadcasts(flown, simulated, tol, uavs=None, until=math.inf):
    for i in (uavs or range(len(simulated))):
        a, b = flown[i][:, 0], simulated[i][:, 0]
        a, b = a[a < until], b[b < until]
        assert abs(len(a) - len(b)) <= 1, (i + 1, a, b)
        n = min(len(a), len(b))
        assert np.max(np.abs(a[:n] - b[:n]), initial=0.0) <= tol, (i + 1, a[:n] - b[:n], tol)


def run_launch(tmp_path, name, *, key=None, overrides=None, on_start=None):
    link = Link(url=URL, channel=channel(), key=key)
    key_file = None
    if key is not None:
        key_file = tmp_path / "team.key"
        key_file.write_bytes(key)
    values = {"duration": str(DURATION)} | dict(overrides or {})
    return launch("paper_simulation", tmp_path / name, overrides=values, rate=RATE, link=link,
                  key_file=None if key_file is None else str(key_file), on_start=on_start,
                  stream=open(os.devnull, "w")), link


@pytest.mark.slow
def test_a_launched_team_broadcasts_as_the_simulated_one(tmp_path):
    outcome, _ = run_launch(tmp_path, "team")
    s = outcome.summary
    onboard = s["onboard"]
    assert s["status"] == "completed"
    assert [u["status"] for u in onboard["uavs"]] == ["completed"] * 3
    latency = onboard["latency_s"]
    assert latency["count"] > 10 and 0.0 < latency["median"] <= latency["max"]
    assert onboard["clock_skew_s"]["pairs"] and onboard["clock_skew_s"]["max_abs"] is not None
    # one host: the skew is within the latency that estimates it
    assert onboard["clock_skew_s"]["max_abs"] <= latency["max"]
    assert all(v == 0 for v in onboard["dropped"].values())
    simulated = reference()
    tol = tolerance(onboard)
    assert tol < 0.2, onboard     # a packet late by more than this would be a fault here
    assert_same_broadcasts(outcome.run.broadcasts, simulated.broadcasts, tol)
    # the merged folder is what `run` writes
    folder = tmp_path / "team"
    for name in ("events.csv", "summary.json", "timeseries.npz", "scenario.yaml",
                 "fig4_gamma.png"):
        assert (folder / name).exists(), name
    assert sum(1 for _ in open(folder / "events.csv")) - 1 == sum(s["broadcasts"])


@pytest.mark.slow
def test_a_dead_process_is_that_uavs_radio_failure(tmp_path):
    killed = {}

    def kill_halfway(team):
        wall = team.epoch + 0.5 * DURATION / RATE
        time.sleep(max(0.0, wall - time.time()))
        team.processes[1].send_signal(signal.SIGKILL)         # UAV 2, the middle of the path
        killed["at"] = (time.time() - team.epoch) * RATE

    outcome, _ = run_launch(tmp_path, "team", on_start=kill_halfway)
    s = outcome.summary
    uavs = {u["uav"]: u for u in s["onboard"]["uavs"]}
    assert s["status"] == "failed" and "UAV 2 died" in s["reason"]
    assert uavs[2]["status"] == "died" and uavs[2]["exit_code"] == -signal.SIGKILL
    assert killed["at"] <= uavs[2]["at"] <= killed["at"] + 1.0 * RATE
    for i in (1, 3):
        assert uavs[i]["status"] == "completed"
        own = json.loads((tmp_path / "team" / f"uav{i}" / "summary.json").read_text())
        assert own["sim_time_s"] == DURATION
    # UAV 2's broadcasts up to the kill are saved, and are the simulated ones
    flown = outcome.run.broadcasts
    assert len(flown[1]) >= 2 and flown[1][-1, 0] <= killed["at"]
    tol = tolerance(s["onboard"])
    simulated = reference()
    assert_same_broadcasts(flown, simulated.broadcasts, tol, uavs=[1], until=killed["at"] - tol)
    # the others go on as after a radio failure of UAV 2 when it was killed
    failed = reference(**{"faults.radio_failures": f"[{{uav: 2, at: {killed['at']!r}}}]"})
    assert_same_broadcasts(flown, failed.broadcasts, tol, uavs=[0, 2])
    assert (tmp_path / "team" / "uav2" / "packets.csv").stat().st_size > 0


class Injector:
    """Puts the packets a receiver must drop on the team's channel, once UAV 2 has sent its
    second packet (which it replays)."""

    def __init__(self, link, key):
        self.link, self.key = link, key
        self.sent = {}            # reason -> how many UAVs must drop it

    def __call__(self, team):
        bus = lcm.LCM(self.link.url)
        wire = Wire(epoch=team.epoch, n=3, key=self.key)
        heard = []
        bus.subscribe(self.link.channel, lambda ch, data: heard.append(bytes(data)))
        deadline = time.time() + DURATION / RATE + 30
        second = None
        while second is None and time.time() < deadline:
            bus.handle_timeout(50)
            for data in heard:
                packet = wire.read(data)
                if isinstance(packet, Heard) and packet.sender == 2 and packet.k >= 2:
                    second = (data, packet)
        assert second is not None, "UAV 2 did not broadcast twice"
        data, packet = second
        now = (time.time() - team.epoch) * RATE

        def valid(sender=2, **fields):
            args = dict(sender=sender, seq=packet.seq + 10 ** 9, k=packet.k + 50,
                        t_k=packet.t_k, gamma_k=packet.gamma_k, sent_wall=time.time()) | fields
            return wire.encode(**args)

        def versioned(version):
            msg = stcpf_packet_t.decode(valid())
            msg.version = version
            return msg.encode()

        out = [
            ("malformed", 3, b"\x00" * 7),
            ("malformed", 3, valid()[:-5]),
            ("malformed", 3, b"\x12" * len(valid())),
            ("version", 3, versioned(2)),
            ("unsigned", 3, Wire(epoch=team.epoch, n=3).encode(
                sender=2, seq=packet.seq + 10 ** 9, k=packet.k + 50, t_k=packet.t_k,
                gamma_k=packet.gamma_k, sent_wall=time.time())),
            ("bad_signature", 3, Wire(epoch=team.epoch, n=3, key=b"x" * 32).encode(
                sender=2, seq=packet.seq + 10 ** 9, k=packet.k + 50, t_k=packet.t_k,
                gamma_k=packet.gamma_k, sent_wall=time.time())),
            ("foreign", 3, Wire(epoch=team.epoch + 1.0, n=3, key=self.key).encode(
                sender=2, seq=packet.seq + 10 ** 9, k=packet.k + 50, t_k=packet.t_k,
                gamma_k=packet.gamma_k, sent_wall=time.time())),
            ("unknown_sender", 3, valid(sender=7)),
            ("not_finite", 3, valid(gamma_k=math.nan)),
            ("not_finite", 3, valid(t_k=math.inf)),
            # UAV 2 hears its own id: "own"; its neighbours 1 and 3 drop them
            ("future", 2, valid(t_k=now + 100.0)),
            ("replay", 2, data),
        ]
        for reason, count, datagram in out:
            bus.publish(self.link.channel, datagram)
            self.sent[reason] = self.sent.get(reason, 0) + count
            time.sleep(0.002)


def test_invalid_packets_are_dropped_and_counted_and_change_nothing(tmp_path):
    link = Link(url=URL, channel=channel(), key=KEY)
    injector = Injector(link, KEY)
    key_file = tmp_path / "team.key"
    key_file.write_bytes(KEY)
    outcome = launch("paper_simulation", tmp_path / "team", overrides={"duration": str(DURATION)},
                     rate=RATE, link=link, key_file=str(key_file), on_start=injector,
                     stream=open(os.devnull, "w"))
    s = outcome.summary
    assert s["status"] == "completed"
    dropped = s["onboard"]["dropped"]
    assert set(injector.sent) == set(DROP_REASONS) - {"stale"}
    assert dropped == {reason: injector.sent.get(reason, 0) for reason in DROP_REASONS}
    # the receivers' logs name each: UAV 2 heard its forged packets as its own
    per_uav = [json.loads((tmp_path / "team" / f"uav{i}" / "summary.json").read_text())["verdicts"]
               for i in (1, 2, 3)]
    assert per_uav[0]["replay"] == per_uav[2]["replay"] == 1 and per_uav[1]["replay"] == 0
    assert per_uav[1]["own"] >= s["broadcasts"][1] + 2
    assert s["onboard"]["uavs"][0]["status"] == "completed"
    # the run itself: as the simulated one
    assert_same_broadcasts(outcome.run.broadcasts, reference().broadcasts,
                           tolerance(s["onboard"]))


def onboard_argv(uav, link, t0, out, duration):
    return [sys.executable, "-m", "stcpf_drake.cli", "onboard", "paper_simulation",
            "--uav", str(uav), "--t0", t0, "--rate", repr(RATE), "--out", str(out),
            "--lcm-url", link.url, "--channel", link.channel, "--quiet",
            "--set", f"duration={duration}"]


@pytest.mark.slow
def test_a_late_process_joins_as_a_late_start_time(tmp_path):
    link = Link(url=URL, channel=channel())
    duration = 12.0
    late = subprocess.Popen(onboard_argv(1, link, "-", tmp_path / "uav1", duration),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert late.stdout.readline() == b"ready\n"
    epoch = time.time() + 8.0                  # time for the other two to start
    others = [subprocess.Popen(onboard_argv(i, link, repr(epoch), tmp_path / f"uav{i}", duration))
              for i in (2, 3)]
    time.sleep(max(0.0, epoch + 5.0 / RATE - time.time()))     # 5 mission s late
    late.stdin.write(f"{epoch!r}\n".encode())                    # an epoch in the past
    late.stdin.close()
    for p in [late] + others:
        assert p.wait(timeout=120) == 0
    owns = [json.loads((tmp_path / f"uav{i}" / "summary.json").read_text()) for i in (1, 2, 3)]
    assert owns[0]["late"] and not owns[1]["late"] and not owns[2]["late"]
    joined = owns[0]["joined_at"]
    assert 5.0 <= joined < 7.0 and owns[0]["start_time"] == joined
    flown = []
    for i in (1, 2, 3):
        rows = np.loadtxt(tmp_path / f"uav{i}" / "events.csv", delimiter=",", skiprows=1, ndmin=2)
        flown.append(rows[:, 1:])
    assert flown[0][0, 0] == joined                        # its first packet, at t_start
    simulated = simulate(load_scenario("paper_simulation", overrides={
        "duration": str(duration), "team.start_times": f"[{joined!r}, 4.0, 7.0]"}))
    tol = max(o["publication_lag_s"]["max"] for o in owns) + \
        max(o["entry_delay_s"]["max"] for o in owns)
    assert_same_broadcasts(flown, simulated.broadcasts, tol, until=DURATION)
    # and not as the team without the late start
    on_time = reference(duration=duration)
    assert np.max(np.abs(on_time.broadcasts[0][:3, 0] - flown[0][:3, 0])) > 10 * tol


def test_the_wire_tells_each_invalid_packet_by_its_reason():
    wire = Wire(epoch=1000.0, n=3, key=KEY)
    fields = dict(sender=2, seq=5, k=3, t_k=1.5, gamma_k=0.75, sent_wall=1001.5)
    good = wire.read(wire.encode(**fields))
    assert good == Heard(**fields)
    assert wire.read(b"") == "malformed" and wire.read(b"\xff" * 100) == "malformed"
    assert wire.read(wire.encode(**fields)[:-1]) == "malformed"
    assert wire.read(Wire(epoch=1000.0, n=3).encode(**fields)) == "unsigned"
    assert wire.read(Wire(epoch=1000.0, n=3, key=b"y" * 16).encode(**fields)) == "bad_signature"
    tampered = bytearray(wire.encode(**fields))
    tampered[20] ^= 1
    assert wire.read(bytes(tampered)) == "bad_signature"
    assert wire.read(Wire(epoch=1000.5, n=3, key=KEY).encode(**fields)) == "foreign"
    assert wire.read(wire.encode(**fields | {"sender": 4})) == "unknown_sender"
    assert wire.read(wire.encode(**fields | {"gamma_k": math.inf})) == "not_finite"
    assert wire.read(wire.encode(**fields | {"k": -1})) == "malformed"
    assert wire.read(wire.encode(**fields | {"k": 0})).k == 0          # a join request
    unsigned = Wire(epoch=1000.0, n=3)
    assert unsigned.read(unsigned.encode(**fields)) == Heard(**fields)
    msg = stcpf_packet_t.decode(unsigned.encode(**fields))
    msg.version = 9
    assert unsigned.read(msg.encode()) == "version"
    assert set(DROP_REASONS) <= set(VERDICTS)


@pytest.mark.parametrize("argv, message", [
    (["onboard", "paper_simulation", "--uav", "4"], "--uav 4: the team has UAVs 1 to 3"),
    (["onboard", "paper_simulation", "--uav", "1", "--rate", "0"], "--rate 0.0"),
    (["onboard", "paper_simulation", "--uav", "1", "--t0", "soon"], "--t0 'soon'"),
    (["onboard", "paper_simulation", "--uav", "1", "--t0", "1"], "the mission ends at t = 30"),
    (["onboard", "paper_simulation", "--uav", "1", "--lcm-url", "tcpq://x"], "--lcm-url"),
    (["onboard", "paper_simulation", "--uav", "1", "--channel", ""], "--channel ''"),
    (["onboard", "paper_simulation", "--uav", "1", "--key-file", "/no/such/key"],
     "--key-file /no/such/key: cannot be read"),
    (["onboard", "continuous", "--uav", "1"], "coordination.protocol = 'continuous'"),
    (["onboard", "transport_six", "--uav", "1"], "transport"),
    (["launch", "paper_simulation", "--rate", "-1"], "--rate -1.0"),
    (["launch", "paper_simulation", "--lead-in", "nan"], "--lead-in nan"),
    (["launch", "paper_simulation", "--clock-tolerance", "-0.1"], "--clock-tolerance -0.1"),
    (["launch", "paper_simulation", "--lcm-url", "udpm://999.0.0.1:7667"], "--lcm-url"),
    (["launch", "no_such_scenario"], "no bundled scenario of that name"),
    (["launch", "paper_simulation", "--set", "duration=-3"], "duration"),
])
def test_bad_input_is_refused_with_a_message_and_writes_nothing(tmp_path, capfd, argv, message):
    out = tmp_path / "out"
    assert main(argv + ["--out", str(out)]) == EXIT_BAD_INPUT
    err = capfd.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists() or not any(out.rglob("*.*"))


def test_a_short_key_file_is_refused_from_the_command_line(tmp_path):
    key = tmp_path / "short.key"
    key.write_bytes(b"abc")
    done = subprocess.run([sys.executable, "-m", "stcpf_drake.cli", "launch", "paper_simulation",
                           "--key-file", str(key), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == EXIT_BAD_INPUT
    assert "holds 3 bytes; a key needs at least 16" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "out").exists()


def processes_on(name: str) -> list[int]:
    """The pids of this host's processes whose command line holds `name`."""
    out = []
    for entry in os.listdir("/proc"):
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                if name.encode() in f.read():
                    out.append(int(entry))
        except (OSError, ValueError):
            continue
    return out


def test_sigterm_stops_a_launch_merges_what_it_saved_and_leaves_no_process(tmp_path):
    out, name = tmp_path / "team", channel()
    launcher = subprocess.Popen(
        [sys.executable, "-m", "stcpf_drake.cli", "launch", "paper_simulation", "--rate",
         repr(RATE), "--channel", name, "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    events = out / "uav1" / "events.csv"
    while time.time() < deadline and not (events.exists() and
                                          len(events.read_text().splitlines()) >= 3):
        time.sleep(0.05)
    launcher.send_signal(signal.SIGTERM)
    _, err = launcher.communicate(timeout=60)
    assert launcher.returncode == 130 and "Traceback" not in err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted"
    assert [u["status"] for u in s["onboard"]["uavs"]] == ["interrupted"] * 3
    assert s["broadcasts"][0] >= 2 and s["sim_time_s"] < 30.0
    assert processes_on(name) == []
