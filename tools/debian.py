"""Debian packages the tests need (the ARM toolchain and QEMU, chromium), installed with apt-get.

One installer for ``tests/test_embedded.py`` and :func:`tuner_browser.ensure_chromium`: apt-get
waits for the dpkg lock (``make test`` runs test files in parallel workers, so both may install
at once), and a failed install is retried once after ``apt-get update``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from typing import Callable, Sequence

APT_WAIT = ("-o", "DPkg::Lock::Timeout=900")


def can_install() -> bool:
    """Root on a system with apt-get."""
    return os.name == "posix" and os.geteuid() == 0 and shutil.which("apt-get") is not None


def apt_install(packages: Sequence[str], say: Callable[[str], None], tag: str) -> list[str] | None:
    """Install *packages*; None on success, else the last lines apt-get printed.

    Progress (the ``Get:``, ``Unpacking``, ``Setting up`` and ``E:`` lines) goes to *say*, each
    prefixed with ``[tag]``.
    """
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    cmd = ["apt-get", *APT_WAIT, "install", "-y", "--no-install-recommends", *packages]
    tail: list[str] = []
    for attempt in (1, 2):
        say(f"[{tag}] installing {' '.join(packages)} (apt-get, attempt {attempt}) ...")
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        assert proc.stdout is not None
        for line in proc.stdout:
            tail = (tail + [line.rstrip()])[-30:]
            if line.startswith(("Get:", "Setting up", "Unpacking", "E:")):
                say(f"[{tag}]   " + line.rstrip())
        rc = proc.wait()
        say(f"[{tag}] apt-get exit {rc} after {time.perf_counter() - t0:.0f} s")
        if rc == 0:
            return None
        if attempt == 1:
            say(f"[{tag}] apt-get update ...")
            subprocess.run(["apt-get", *APT_WAIT, "update"], env=env, capture_output=True, text=True)
    return tail
