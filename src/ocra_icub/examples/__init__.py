"""Example clients of ``ocra-icub-server`` (run them with ``python -m``).

* :mod:`ocra_icub.examples.hand`: the right hand back and forth along a minimum-jerk path;
* :mod:`ocra_icub.examples.com_sway`: the CoM swaying sideways, streamed at 100 Hz;
* :mod:`ocra_icub.examples.add_remove`: a task added at run time from XML, then removed.

Each takes ``--namespace``, ``--connect`` (or ``--zenoh-config``) and ``--duration``.
"""
