"""The CoM swaying 2 cm sideways at 0.25 Hz, streamed by the client loop at 100 Hz.

Each loop sends the CoM task a position, velocity and acceleration (a sine), as binary
frames, with a 0.3 s lease: if this client dies, the server puts the CoM target back to
wherever the CoM is.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ocra_coms import ClientManager

from ._common import client_options, parser


class CoMSway:
    def __init__(self, amplitude: float = 0.02, frequency: float = 0.25) -> None:
        self.a, self.w = amplitude, 2 * math.pi * frequency

    def initialize(self, client) -> None:
        self.com = client.task("com")
        self.c0 = self.com.get_state()["current"]
        self.com.open_stream(ttl=0.3, on_lost="current")

    def loop(self, client, t: float) -> None:
        s, c = math.sin(self.w * t), math.cos(self.w * t)
        e = np.array([0.0, 1.0, 0.0])
        self.com.stream(self.c0 + self.a * s * e, self.a * self.w * c * e,
                        -self.a * self.w**2 * s * e)

    def release(self, client) -> None:
        self.com.set_desired(self.c0)
        self.com.close_stream()


def main(argv: list[str] | None = None) -> int:
    p = parser("python -m ocra_icub.examples.com_sway", __doc__.splitlines()[0], 8.0)
    args = p.parse_args(argv)
    return ClientManager(CoMSway(), rate=args.rate, **client_options(args)).run(args.duration)


if __name__ == "__main__":
    sys.exit(main())
