"""Onboard runs (one process per UAV, packets over LCM in real time) against the simulated
run of the same scenario, which is the reference: broadcast counts within one, broadcast
times within the latency and scheduling delays the onboard run itself measured."""
import csv
import json
import math
import os
import select
import shutil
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
    # A packet later than this would be a fault: the suite runs in two processes on two
    # cores, beside which the three UAVs' processes were measured up to 0.33 s late.
    assert tol < 0.6, onboard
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


# One UAV per machine: two network stacks (Linux network namespaces) on one link, as two
# UAVs' computers on one network, made inside this host without changing its own network.

ACROSS = "udpm://239.255.76.67:7667?ttl=1"      # the URL for UAVs on other computers
# A process that counts the datagrams it hears on the group's channels TTL0 and TTL1 and
# prints the counts; as `talk` it first sends five on each, TTL0 with ttl=0, TTL1 with ttl=1.
PROBE = """
import json, select, sys, time, lcm
group, role = sys.argv[1], sys.argv[2]
heard = {"TTL0": 0, "TTL1": 0}
bus = lcm.LCM(f"udpm://{group}?ttl=0")
for name in heard:
    bus.subscribe(name, lambda channel, data: heard.__setitem__(channel, heard[channel] + 1))
print("ready", flush=True)
if role == "talk":
    loud = lcm.LCM(f"udpm://{group}?ttl=1")
    for _ in range(5):
        bus.publish("TTL0", b"probe")
        loud.publish("TTL1", b"probe")
    end = time.time() + 0.5
    while time.time() < end:
        bus.handle_timeout(50)
else:                                   # until its standard input closes, and a little more
    while not select.select([sys.stdin], [], [], 0)[0]:
        bus.handle_timeout(50)
    for _ in range(5):
        bus.handle_timeout(50)
print(json.dumps(heard), flush=True)
"""


class TwoHosts:
    """Two network namespaces, `a` (10.77.0.1/24) and `b` (10.77.0.2/24), joined by a veth
    pair, each with `lo` up: two computers on one link. The pair is made inside `a` and
    its end moved to `b`, so that the host's own interfaces and routes never change.
    `spawn` starts a process in one of them; `close` ends every process still running and
    deletes both namespaces (and with them the pair)."""

    ADDRESSES = {"a": "10.77.0.1/24", "b": "10.77.0.2/24"}

    def __init__(self, ip: str, tag: str):
        self.ip = ip
        self.names = {host: f"stcpf-{tag}-{host}" for host in "ab"}
        self.made, self.processes = [], []

    def _ip(self, *args):
        """Runs `ip args`; None, or what it said when it failed."""
        done = subprocess.run([self.ip, *args], capture_output=True, text=True, timeout=10)
        return None if done.returncode == 0 else \
            f"`ip {' '.join(args)}` failed: {done.stderr.strip() or done.returncode}"

    def make(self):
        """Makes the namespaces and their link; None, or why they could not be made."""
        a, b = self.names["a"], self.names["b"]
        for host in "ab":
            why = self._ip("netns", "add", self.names[host])
            if why:
                return why
            self.made.append(self.names[host])
        steps = [("-n", a, "link", "add", "veth-a", "type", "veth", "peer", "name", "veth-b",
                  "netns", b)]
        for host in "ab":
            name, dev = self.names[host], f"veth-{host}"
            steps += [("-n", name, "addr", "add", self.ADDRESSES[host], "dev", dev),
                      ("-n", name, "link", "set", "lo", "up"),
                      ("-n", name, "link", "set", dev, "up")]
        return next(filter(None, (self._ip(*step) for step in steps)), None)

    def add_multicast_routes(self):
        """The route that sends multicast (224.0.0.0/4) out on the veth, in each host."""
        for host in "ab":
            why = self._ip("-n", self.names[host], "route", "add", "224.0.0.0/4", "dev",
                           f"veth-{host}")
            assert why is None, why

    def spawn(self, host: str, argv: list, **popen) -> subprocess.Popen:
        p = subprocess.Popen([self.ip, "netns", "exec", self.names[host], *argv], **popen)
        self.processes.append(p)
        return p

    def close(self):
        try:
            for p in self.processes:
                if p.poll() is None:
                    p.kill()
                p.wait(timeout=10)
                for stream in (p.stdin, p.stdout, p.stderr):
                    if stream is not None:
                        stream.close()
        finally:
            for name in reversed(self.made):
                subprocess.run([self.ip, "netns", "delete", name], capture_output=True,
                               timeout=10)


@pytest.fixture
def two_hosts(request):
    """Two network stacks on one link (TwoHosts), deleted whatever the test does; the
    test is skipped where they cannot be made."""
    if os.geteuid() != 0:
        pytest.skip("network namespaces need root (`ip netns add`)")
    ip = shutil.which("ip", path=os.environ.get("PATH", os.defpath) + ":/usr/sbin:/sbin")
    if ip is None:
        pytest.skip("no `ip` command (Debian's iproute2) to make network namespaces")
    hosts = TwoHosts(ip, uuid.uuid4().hex[:8])
    request.addfinalizer(hosts.close)
    why = hosts.make()
    if why:
        pytest.skip(f"two network namespaces cannot be made here: {why}")
    return hosts


def line_by(stream, deadline: float) -> bytes:
    """The next line of a process's output, or b"" if none comes by `deadline`."""
    if select.select([stream], [], [], max(0.0, deadline - time.time()))[0]:
        return stream.readline()
    return b""


def test_multicast_needs_a_route_and_ttl_1_to_reach_another_computer(two_hosts, tmp_path):
    # no multicast route: the onboard process refuses its URL, nothing runs
    done = two_hosts.spawn("a", onboard_argv(1, Link(url=ACROSS, channel=channel()), "-",
                                             tmp_path / "uav1", DURATION),
                           stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE)
    _, err = done.communicate(timeout=120)
    assert done.returncode == EXIT_BAD_INPUT and "Traceback" not in err.decode()
    assert f"--lcm-url {ACROSS}: cannot be opened" in err.decode()
    assert not (tmp_path / "uav1").exists()
    # with the route, ttl=0 stays in its own stack and ttl=1 reaches the other
    two_hosts.add_multicast_routes()
    group = ACROSS.split("//")[1].split("?")[0]
    deadline = time.time() + 60
    listener = two_hosts.spawn("b", [sys.executable, "-c", PROBE, group, "listen"],
                               stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    assert line_by(listener.stdout, deadline) == b"ready\n"
    talker = two_hosts.spawn("a", [sys.executable, "-c", PROBE, group, "talk"],
                             stdout=subprocess.PIPE)
    assert line_by(talker.stdout, deadline) == b"ready\n"
    own = json.loads(line_by(talker.stdout, deadline))
    listener.stdin.close()
    other = json.loads(line_by(listener.stdout, deadline))
    assert own == {"TTL0": 5, "TTL1": 5}
    assert other == {"TTL0": 0, "TTL1": 5}


def test_uavs_on_two_network_stacks_broadcast_as_the_simulated_team(two_hosts, tmp_path):
    """UAVs 1 and 3 on one computer and UAV 2, the middle of the path (both links of the
    graph), on the other, with the URL for UAVs on other computers."""
    two_hosts.add_multicast_routes()
    link = Link(url=ACROSS, channel=channel())
    where = {1: "a", 2: "b", 3: "a"}
    processes = {}
    for i, host in where.items():
        with open(tmp_path / f"uav{i}.log", "wb") as log:
            processes[i] = two_hosts.spawn(
                host, onboard_argv(i, link, "-", tmp_path / f"uav{i}", DURATION),
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log)

    def log(i):
        return (tmp_path / f"uav{i}.log").read_text(errors="replace")[-2000:]

    deadline = time.time() + 120               # to build the Diagrams
    for i, p in processes.items():
        assert line_by(p.stdout, deadline) == b"ready\n", (i, log(i))
    epoch = time.time() + 1.0
    for p in processes.values():
        p.stdin.write(f"{epoch!r}\n".encode())
        p.stdin.close()
    deadline = epoch + DURATION / RATE + 60
    for i, p in processes.items():
        assert p.wait(timeout=max(1.0, deadline - time.time())) == 0, (i, log(i))
    owns = {i: json.loads((tmp_path / f"uav{i}" / "summary.json").read_text())
            for i in where}
    assert all(o["status"] == "completed" and o["sim_time_s"] == DURATION
               for o in owns.values()), owns
    assert all(o["verdicts"][r] == 0 for o in owns.values() for r in DROP_REASONS)
    # every packet a consensus took crossed from the other stack
    taken = {i: {int(float(r["sender"])) for r in csv.DictReader(
        (tmp_path / f"uav{i}" / "packets.csv").read_text().splitlines())
        if r["verdict"] == "accepted"} for i in where}
    assert taken == {1: {2}, 2: {1, 3}, 3: {2}}
    flown = [np.loadtxt(tmp_path / f"uav{i}" / "events.csv", delimiter=",", skiprows=1,
                        ndmin=2)[:, 1:] for i in where]
    tol = max(o["publication_lag_s"]["max"] for o in owns.values()) + \
        max(o["entry_delay_s"]["max"] for o in owns.values())
    assert_same_broadcasts(flown, reference().broadcasts, tol)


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
    (["onboard", "continuous", "--uav", "1"], "coordination = !Continuous"),
    (["onboard", "transport_six", "--uav", "1"], "transport"),
    (["launch", "paper_simulation", "--rate", "-1"], "--rate -1.0"),
    (["launch", "paper_simulation", "--lead-in", "nan"], "--lead-in nan"),
    (["launch", "paper_simulation", "--clock-tolerance", "-0.1"], "--clock-tolerance -0.1"),
    (["launch", "paper_simulation", "--lcm-url", "udpm://999.0.0.1:7667"], "--lcm-url"),
    (["launch", "no_such_scenario"], "no bundled scenario of that name"),
    (["launch", "paper_simulaton"], "did you mean 'paper_simulation'?"),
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
