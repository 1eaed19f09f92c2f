"""The undertaker of a Ray cluster that a ``--backend ray`` run started on this machine.

``ray.init`` without an address starts a head node (GCS, raylet, agents, workers) as children
of the driver. When the driver ends normally, Ray's own exit hook stops them; killed (``kill
-9``, the out-of-memory killer) it cannot, and they lived on, a worker still writing frames,
the agents holding memory for a minute, the session folder left in the system temp folder.

So the driver starts this process first, in a session of its own, holding the read end of a
pipe whose write end only the driver has. When the driver is gone, however it ended, the read
returns; this process then ends every process whose environment names the cluster's own temp
folder (``RAY_TMPDIR``, which every Ray process of that cluster inherits and no other has),
and removes the folder. Run as ``python -m pipeline.jobs.ray_reaper FOLDER``.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import time
from pathlib import Path

GRACE_S = 3.0  # after SIGTERM, before SIGKILL


def cluster_pids(folder: str) -> list[int]:
    """Processes whose environment holds ``RAY_TMPDIR=folder`` (this one excepted)."""
    tag = f"RAY_TMPDIR={folder}".encode() + b"\0"
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit() or int(entry) == os.getpid():
            continue
        try:
            env = Path(f"/proc/{entry}/environ").read_bytes() + b"\0"
        except OSError:  # gone, or another user's
            continue
        if b"\0" + tag in b"\0" + env:
            found.append(int(entry))
    return found


def end(pids: list[int]) -> None:
    """SIGTERM ``pids``, then SIGKILL those still there after :data:`GRACE_S`."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + GRACE_S
        while sig == signal.SIGTERM and time.monotonic() < deadline:
            pids = [p for p in pids if Path(f"/proc/{p}").exists() and not _zombie(p)]
            if not pids:
                return
            time.sleep(0.05)


def _zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (OSError, IndexError):
        return True


def main(folder: str) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C at the terminal is the driver's to handle
    sys.stdin.buffer.read()  # returns when the driver's end of the pipe closes: it has exited
    end(cluster_pids(folder))
    shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main(sys.argv[1])
