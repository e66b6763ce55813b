"""A client written from docs/protocol.md alone: plain zenoh, json and struct, no ocra.

    python raw_client.py ENDPOINT [NAMESPACE]

Lists the tasks, streams a minimum-jerk path for the right hand (5 cm forward, 5 cm up,
in 1.5 s, at 100 Hz) as reference frames, then reads the hand's position from the task
state frames and prints one JSON line: {"tasks": [...], "start": [...], "goal": [...],
"reached": [...], "distance": d, "ref_seq": n}.
"""

import json
import struct
import sys
import threading
import time

import zenoh

ep = sys.argv[1]
ns = sys.argv[2] if len(sys.argv) > 2 else "ocra"
conf = zenoh.Config()
conf.insert_json5("mode", '"client"')
conf.insert_json5("connect/endpoints", json.dumps([ep]))
conf.insert_json5("scouting/multicast/enabled", "false")
conf.insert_json5("transport/link/tx/queue/size/interactive_high", "16")  # no lost reply
for _attempt in range(150):  # a client session fails to open until the server listens
    try:
        session = zenoh.open(conf)
        break
    except zenoh.ZError:
        time.sleep(0.2)
else:
    sys.exit("no server")


def request(key, op, **args):
    payload = json.dumps({"v": 1, "op": op, "args": args}).encode()
    for reply in session.get(key, payload=payload, timeout=5.0):
        msg = json.loads(reply.ok.payload.to_bytes())
        if not msg["ok"]:
            raise RuntimeError(msg["error"])
        return msg["result"]
    raise RuntimeError(f"no reply from {key}")


for _ in range(100):  # the server may still be starting
    try:
        request(f"{ns}/rpc", "hello")
        break
    except RuntimeError:
        time.sleep(0.2)

tasks = [t["name"] for t in request(f"{ns}/rpc", "list_tasks")]
start = request(f"{ns}/task/r_hand/rpc", "get_state")["current"]
goal = [start[0] + 0.05, start[1], start[2] + 0.05]

latest = {}
got = threading.Event()


def on_task_state(sample):
    raw = sample.payload.to_bytes()
    magic, ver, kind, _form, _active, _, cycle, _t = struct.unpack_from("<2sBBBBHQd", raw)
    if magic != b"OS" or ver != 1 or kind != 2:
        return
    n_cur, n_des, n_err, _, ref_seq, _ref_cycle = struct.unpack_from("<HHHHQQ", raw, 24)
    values = struct.unpack_from(f"<{n_cur + n_des + n_err}d", raw, 48)
    latest.update(current=list(values[:n_cur]), ref_seq=ref_seq, cycle=cycle)
    got.set()


sub = session.declare_subscriber(f"{ns}/state/task/r_hand", on_task_state)
pub = session.declare_publisher(f"{ns}/task/r_hand/ref", priority=zenoh.Priority.REAL_TIME,
                                express=True)
T, rate = 1.5, 100.0
t0 = time.perf_counter()
seq = 0
while True:
    t = time.perf_counter() - t0
    tau = min(t / T, 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
    dds = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
    d = [g - p for g, p in zip(goal, start, strict=True)]
    seq += 1
    frame = struct.pack("<2sBBBBHQd", b"OR", 1, 1, 0b11, 0, 0, seq, time.time())
    frame += struct.pack("<9d", *[p + s * e for p, e in zip(start, d, strict=True)],
                         *[ds * e for e in d], *[dds * e for e in d])
    pub.put(frame)
    if tau >= 1.0:
        break
    time.sleep(1.0 / rate)

deadline = time.monotonic() + 20.0
reached = None
while time.monotonic() < deadline:
    got.clear()
    got.wait(1.0)
    if latest.get("ref_seq") == seq:
        reached = latest["current"]
        dist = sum((a - b) ** 2 for a, b in zip(reached, goal, strict=True)) ** 0.5
        if dist < 0.01:
            break
    time.sleep(0.05)
dist = None
if reached is not None:
    dist = sum((a - b) ** 2 for a, b in zip(reached, goal, strict=True)) ** 0.5
print(json.dumps({"tasks": tasks, "start": start, "goal": goal, "reached": reached,
                  "distance": dist, "ref_seq": latest.get("ref_seq"), "sent": seq}))
sub.undeclare()
pub.undeclare()
session.close()
