"""A task added at run time from XML text, used, then removed.

Adds a ``l_hand_reach`` Cartesian task on ``l_hand`` (the standing set's ``l_hand`` task is
deactivated meanwhile), moves its target 4 cm up by request, waits, then removes it. A task
set with an error would be refused whole (the reply lists every problem) and change nothing.
"""

from __future__ import annotations

import sys

import numpy as np

from ocra_coms import ClientManager

from ._common import client_options, parser

TASK = """<taskset robot="icub">
  <task name="l_hand_reach" type="cartesian">
    <segment>l_hand</segment>
    <params kp="60" weight="50"/>
  </task>
</taskset>
"""


class AddRemove:
    def __init__(self, hold: float = 2.0) -> None:
        self.hold = hold
        self.added = False

    def initialize(self, client) -> None:
        print("added:", client.add_tasks(TASK), flush=True)
        self.added = True
        client.task("l_hand").deactivate()  # the standing set's own l_hand task
        self.task = client.task("l_hand_reach")
        p = self.task.get_state()["current"]
        self.task.set_desired(p + np.array([0.0, 0.0, 0.04]))

    def loop(self, client, t: float) -> bool:
        return t < self.hold

    def release(self, client) -> None:
        if self.added:
            print("error before removal (m):", np.round(self.task.get_error(), 4), flush=True)
            client.remove_tasks("l_hand_reach")
            client.task("l_hand").activate()
            print("removed; tasks now:", client.task_names(), flush=True)


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m ocra_icub.examples.add_remove", __doc__.splitlines()[0], 5.0)
    args = p.parse_args(argv)
    return ClientManager(AddRemove(), rate=args.rate, **client_options(args)).run(args.duration)


if __name__ == "__main__":
    sys.exit(main())
