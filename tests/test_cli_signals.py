"""SIGTERM and SIGINT at several moments of run, crn ssa and sweep.

Each interrupted command must end within a few seconds with exit status 143
(SIGTERM) or 130 (SIGINT) and one line on stderr, leave no ``.partial``
folder, keep the files already in ``--out``, and (sweep) leave no worker
process behind.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from experiments.outputs import atomic_output_dir

EXE = str(Path(sys.executable).with_name("swarm-assembly"))
EXIT = {signal.SIGTERM: 143, signal.SIGINT: 130}
END_WITHIN_S = 10.0

NETWORK = ('[initial]\nA = 100000\n[[reactions]]\nequation = "A -> B"\nrate = 1.0\n'
           '[[reactions]]\nequation = "B -> A"\nrate = 1.0\n')
SWEEP = ('kind = "python"\nreplicates = 12\nseed = 3\n[base]\n'
         'target = "sweep_fixtures.toy_jobs:birth_curve"\nbusy_s = 0.3\n[grid]\nrate = [0.1]\n')


def _session_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _interrupt(argv: list[str], sig: signal.Signals, when, cwd: Path) -> tuple[int, str, float]:
    """Start the command, wait until ``when()`` is true, send ``sig``; return
    (status, stderr, seconds from the signal to the end)."""
    proc = subprocess.Popen([EXE, *argv], cwd=cwd, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not when() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, f"the command ended before the signal: {proc.stderr.read()}"
    sent = time.monotonic()
    os.kill(proc.pid, sig)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    took = time.monotonic() - sent
    give = time.monotonic() + 10
    while _session_alive(proc.pid) and time.monotonic() < give:
        time.sleep(0.1)
    assert not _session_alive(proc.pid), "a child process outlived the command"
    return proc.returncode, err, took


def _after(seconds: float):
    start = time.monotonic()
    return lambda: time.monotonic() - start >= seconds


def _check(status: int, err: str, took: float, sig: signal.Signals, out: Path) -> None:
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == EXIT[sig], err
    assert len(lines) == 1, err
    assert "interrupted by" in lines[0] and sig.name in lines[0]
    assert "Traceback" not in err
    assert took < END_WITHIN_S, f"{took:.1f} s"
    assert not list(out.parent.glob(f".{out.name}.partial-*"))
    assert (out / "earlier.txt").read_text() == "kept\n"


def _prepare(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / "earlier.txt").write_text("kept\n")
    return out


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize("moment", ["starting", "simulating"])
def test_run_interrupted(tmp_path, sig, moment):
    out = _prepare(tmp_path)
    if moment == "starting":  # past the interpreter's start, before the simulation
        when = _after(1.5)
    else:  # the partial folder exists once the simulation has started
        def when():
            return bool(list(tmp_path.glob(".out.partial-*")))
    argv = ["run", "--duration", "600", "--quiet", "--out", str(out)]
    status, err, took = _interrupt(argv, sig, when, tmp_path)
    _check(status, err, took, sig, out)
    assert sorted(p.name for p in out.iterdir()) == ["earlier.txt"]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize("moment", [1.5, 3.0])
def test_crn_ssa_interrupted_inside_the_kernel(tmp_path, sig, moment):
    out = _prepare(tmp_path)
    network = tmp_path / "net.toml"
    network.write_text(NETWORK)
    # about 9e7 events (propensity 1e5/s for 900 s, under the 1e8 cap): several seconds of
    # kernel time even on a quiet machine, so the signal lands inside it
    argv = ["crn", "ssa", "--network", str(network), "--t-end", "900", "--points", "5",
            "--trajectories", "1", "--out", str(out)]
    status, err, took = _interrupt(argv, sig, _after(moment), tmp_path)
    _check(status, err, took, sig, out)
    assert sorted(p.name for p in out.iterdir()) == ["earlier.txt"]


def _parts(out: Path) -> int:
    parts = out / "parts"
    return sum(1 for p in parts.iterdir() if p.name.startswith("r")) if parts.is_dir() else 0


@pytest.mark.parametrize(("sig", "moment"), [(signal.SIGTERM, "starting"),
                                             (signal.SIGTERM, "running"),
                                             (signal.SIGINT, "running")])
def test_sweep_interrupted_then_resumed(tmp_path, sig, moment):
    out = _prepare(tmp_path)
    config = tmp_path / "sweep.toml"
    config.write_text(SWEEP)
    when = _after(1.5) if moment == "starting" else (lambda: _parts(out) >= 2)
    argv = ["sweep", str(config), "--out", str(out), "--workers", "2", "--quiet"]
    status, err, took = _interrupt(argv, sig, when, tmp_path)
    _check(status, err, took, sig, out)
    assert "resume" in err
    assert not list((out / "parts").glob(".tmp-*")) if (out / "parts").is_dir() else True
    if moment == "starting":
        return
    done = subprocess.run([EXE, *argv], capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert "12 runs, 12 ok, 0 failed" in done.stdout


def test_sigkill_of_the_sweep_leaves_no_pool_worker(tmp_path):
    out = tmp_path / "out"
    config = tmp_path / "sweep.toml"
    config.write_text(SWEEP)
    proc = subprocess.Popen([EXE, "sweep", str(config), "--out", str(out), "--workers", "2",
                             "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while _parts(out) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    give = time.monotonic() + 10
    while _session_alive(proc.pid) and time.monotonic() < give:
        time.sleep(0.1)
    assert not _session_alive(proc.pid), "pool workers outlived the killed sweep"


def test_stale_partial_of_a_killed_process_is_removed(tmp_path):
    out = tmp_path / "out"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.partial-{dead.pid}-0123abcd"
    stale.mkdir()
    (stale / "half.csv").write_text("half")
    mine = tmp_path / f".out.partial-{os.getpid()}-0123abcd"
    mine.mkdir()
    with atomic_output_dir(out) as tmp:
        (tmp / "whole.csv").write_text("whole")
    assert not stale.exists()
    assert mine.exists(), "a partial folder of a live process was removed"
    assert (out / "whole.csv").read_text() == "whole"
    assert (out.stat().st_mode & 0o777) == 0o777 & ~_umask()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_swallowed_signal_still_stops_the_commit(tmp_path):
    """A library that swallows the handler's exception (a bare except) does not
    let the command write its results: the commit raises the pending signal."""
    from experiments import signals

    old = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    try:
        signals.install()
        out = tmp_path / "out"
        with pytest.raises(signals.Terminated):
            with atomic_output_dir(out) as tmp:
                (tmp / "result.csv").write_text("x\n")
                try:  # what a careless library does
                    os.kill(os.getpid(), signal.SIGTERM)
                    time.sleep(0.5)
                except BaseException:
                    pass
        assert not out.exists() and not list(tmp_path.glob(".out.partial-*"))
        assert isinstance(signals.pending(), signals.Terminated)
        signals.install()
        assert signals.pending() is None
    finally:
        signal.signal(signal.SIGTERM, old[0])
        signal.signal(signal.SIGINT, old[1])


def test_a_handlers_exception_swallowed_by_c_code_stays_off_stderr(monkeypatch):
    """A signal raised inside a ctypes callback (numba's cache notification) is
    reported by Python as "Exception ignored"; the command's one line must stay alone."""
    import types

    from experiments import signals

    seen = []
    monkeypatch.setattr(signals, "_received", [signal.SIGINT])
    monkeypatch.setattr(signals, "_previous_hook", [seen.append])
    ours = types.SimpleNamespace(exc_value=KeyboardInterrupt(), exc_type=KeyboardInterrupt)
    other = types.SimpleNamespace(exc_value=ValueError("x"), exc_type=ValueError)
    signals.quiet_unraisable(ours)
    signals.quiet_unraisable(other)
    assert seen == [other]  # only the unrelated one reaches the hook it replaced
    monkeypatch.setattr(signals, "_received", [])
    signals.quiet_unraisable(ours)  # no signal recorded: not ours to hide
    assert seen == [other, ours]


def test_install_chains_the_unraisable_hook_once(monkeypatch):
    from experiments import signals

    def before(unraisable):
        return None

    monkeypatch.setattr(sys, "unraisablehook", before)
    monkeypatch.setattr(signals, "_previous_hook", [sys.__unraisablehook__])
    old_int, old_term = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    try:
        signals.install()
        signals.install()
        assert sys.unraisablehook is signals.quiet_unraisable
        assert signals._previous_hook == [before]
    finally:
        signal.signal(signal.SIGINT, old_int)
        signal.signal(signal.SIGTERM, old_term)


def test_a_signal_inside_the_jit_compiler_is_taken_again_after_it(monkeypatch):
    """Raised inside numba's compiler (a ctypes callback swallows it and leaves a
    half-built kernel), the interruption would end in another error: it waits."""
    import types

    from experiments import signals

    def frame(path, back=None):
        return types.SimpleNamespace(f_code=types.SimpleNamespace(co_filename=path), f_back=back)

    ours = frame("/x/experiments/cli.py")
    compiling = frame("/v/site-packages/llvmlite/binding/executionengine.py",
                      frame("/v/site-packages/numba/core/dispatcher.py", ours))
    assert signals.in_compiler(compiling) and not signals.in_compiler(ours)
    assert not signals.in_compiler(None)
    sent = []

    class Timer:
        def __init__(self, delay, fn, args):
            sent.append((delay, fn, args))
            self.daemon = False

        def start(self):
            assert self.daemon

    monkeypatch.setattr(signals.threading, "Timer", Timer)
    monkeypatch.setattr(signals, "_received", [])
    signals._raise_interrupt(signal.SIGINT, compiling)  # no exception: sent again later
    signals._raise_terminated(signal.SIGTERM, compiling)
    assert [(d, a[1]) for d, _, a in sent] == [(signals.DEFER_S, signal.SIGINT),
                                               (signals.DEFER_S, signal.SIGTERM)]
    assert all(fn is os.kill and a[0] == os.getpid() for _, fn, a in sent)
    assert signals._received == [signal.SIGINT, signal.SIGTERM]
    with pytest.raises(KeyboardInterrupt):
        signals._raise_interrupt(signal.SIGINT, ours)
    with pytest.raises(signals.Terminated):
        signals._raise_terminated(signal.SIGTERM, ours)
