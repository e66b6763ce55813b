"""``ocra-plot FILE [-o OUT.png]``: draw a recorded run (a telemetry ``.npz``) to a PNG.

The file is one written by :meth:`ocra_utils.Recorder.save` (``ocra-demo --log``, the
controller server, your own loop). Channels it understands (SI units, one row per cycle):

* ``t``: time [s], the x axis (else the cycle index);
* ``error/<task>``: a task's error [m or rad], drawn as its norm on a log scale;
* ``com`` and ``com_ref``: measured and reference CoM (3,) [m]: their lateral (y) part;
* ``tau_ratio``: ``|tau| / tau_max`` per joint: the largest over the joints and the few
  joints with the largest peaks, named after the run's ``meta["joints"]``; or ``tau`` [Nm];
* ``force/<contact>``: the measured force (3,) or wrench (6,) [N, Nm] of a contact, and
  ``qp_force/<contact>``: the QP's (3,) [N]: their normal (z) components;
* ``cycle_time`` and ``time/<phase>``: seconds per cycle and per phase, drawn in ms on a log
  scale with the 1 ms budget line;
* ``eom_residual``: the relative equations-of-motion residual, log scale.

``--channel NAME`` adds a panel for any other channel. Exit status: 0 when the picture is
written, 1 for a file that cannot be read or holds nothing to plot, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ocra_utils import OcraError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ocra-plot``."""
    parser = _Parser(
        prog="ocra-plot",
        description="Draw a recorded run (.npz telemetry) to a PNG: task errors, CoM sway, "
                    "torque ratios, contact forces, cycle times against the 1 ms budget.",
        epilog="Example: ocra-demo --log run.npz && ocra-plot run.npz -o run.png",
    )
    parser.add_argument("file", help="a telemetry .npz file (Recorder.save, ocra-demo --log)")
    parser.add_argument("-o", "--output", metavar="PNG",
                        help="the image to write (default: FILE with the suffix .png)")
    parser.add_argument("--channel", action="append", default=[], metavar="NAME",
                        help="also draw this channel (repeatable)")
    parser.add_argument("--title", help="a title over the figure (default: the file name)")
    args = parser.parse_args(argv)
    path = Path(args.file)
    out = Path(args.output) if args.output else path.with_suffix(".png")
    if out.resolve() == path.resolve():
        parser.error(f"the output {str(out)!r} would overwrite the input")
    try:
        from ocra_utils.plots import plot_run

        plot_run(path, out, args.channel, title=args.title or path.name)
    except ModuleNotFoundError as exc:
        print(f"ocra-plot: {exc}", file=sys.stderr)
        return 1
    except (OcraError, OSError) as exc:
        print(f"ocra-plot: {exc}", file=sys.stderr)
        return 1
    print(f"ocra-plot: {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
