"""The tools for firmware, side by side: :mod:`aiactl.embedded.export` writes a
controller's C header (``aiactl export``; the fixed-point initialiser with
``--fixed``), :mod:`aiactl.embedded.golden` the golden vectors the target
replays (``python -m aiactl.embedded.golden``).  The firmware itself, its
build and the QEMU runs are in the repository's ``embedded/`` and
``examples/firmware/`` (docs/embedded.md).
"""
