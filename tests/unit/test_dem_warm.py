"""The kernel cache is filled by one process at a time (fedem._jit.warm)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from fedem import _jit

ROOT = Path(__file__).resolve().parents[2]

# a stand-in for a compile: records that it ran, and takes long enough (3 s; both
# processes start together and import in about the same time) for the other
# process to arrive while the lock is held
WORKER = textwrap.dedent("""
    import sys, time
    from fedem import _jit
    _jit.CACHE_DIR = sys.argv[1]
    def run():
        with open(sys.argv[2], "a") as f:
            f.write("start\\n")
        time.sleep(3.0)
        with open(sys.argv[2], "a") as f:
            f.write("end\\n")
    _jit.warm("probe", run)
    _jit.warm("probe", run)  # once per process
""")


def test_two_processes_compile_once_and_the_second_waits(tmp_path):
    log = tmp_path / "runs.txt"
    cmd = [sys.executable, "-c", WORKER, str(tmp_path / "cache"), str(log)]
    procs = [subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    errs = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    # one run, whole: the other process waited for it and found the marker
    assert log.read_text().split() == ["start", "end"]
    assert sum("compiling the probe kernels" in e for e in errs) == 1
    assert (tmp_path / "cache" / "warm-probe").exists()
    # a later process finds the marker and runs nothing
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, timeout=120)
    assert log.read_text().split() == ["start", "end"]


def test_without_a_writable_cache_it_still_runs(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setattr(_jit, "CACHE_DIR", str(blocker / "cache"))  # under a file: no mkdir
    monkeypatch.setattr(_jit, "_WARM", set())
    ran = []
    _jit.warm("probe", lambda: ran.append(1))
    assert ran == [1]
