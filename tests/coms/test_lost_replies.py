"""No reply is lost when the machine is short of cores.

Requests and replies travel with congestion control DROP (the control thread must never
wait for a client's link). zenoh then drops a message that finds its link's queue full
for 1 ms; with zenoh's default of 2 queued batches, a reply and its end filled it whenever
zenoh's sending thread did not get a core in time, and on a loaded 2-core machine a
fuzz run of 12 000 requests lost one in each of 4 runs (the client's query timed out).
``ocra_coms.session`` gives that priority 16 slots. This test loads every core with busy
processes while a client sends requests one after another to the real-time server, with
bursts of reference frames between them as a streaming client sends.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from ocra_coms import ControllerClient, wire

from .helpers import server_process

pytestmark = pytest.mark.slow

N_REQUESTS = int(os.environ.get("OCRA_LOAD_REQUESTS", 6000))


def test_no_reply_is_lost_with_every_core_busy():
    burners = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
               for _ in range(os.cpu_count() or 2)]
    try:
        with server_process("--state-rate", "100") as (proc, ep):
            with ControllerClient(connect=ep, timeout=60.0, request_timeout=5.0) as client:
                client.robot_state(timeout=30.0)
                hand = client.task("r_hand")
                frame = wire.encode_reference("position", hand.get_state()["desired"])
                keys = [("status", client.status), ("get_state", hand.get_state),
                        ("ping", client.ping)]
                for i in range(N_REQUESTS):
                    keys[i % len(keys)][1]()  # raises ServerUnavailableError if lost
                    if i % 50 == 0:
                        for _ in range(100):
                            client.session.put("ocra/task/nope/ref", frame)
                client.stop_server()
            proc.wait(30)
    finally:
        for b in burners:
            b.kill()
            b.wait()
