"""Output that survives a crash, exact restarts, and reproducibility.

A `sphjax run` in a subprocess is killed (SIGKILL) after some chunks; the file it leaves is
readable, and `resume` / `sphjax run --resume` continue it to the same final state as an
uninterrupted run, bit for bit: the checkpoint holds the neighbour list itself, so the resumed
run sums the same pairs in the same order (a re-built list would list them in another order and
differ by round-off, ~1e-16 in positions). square_drop(dx=1/20): 400 particles, 200 steps, in
chunks of 10 steps, with 4 neighbour-list rebuilds on the way.
"""
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np
import pytest

import sphjax
from sphjax import cli, io
from sphjax.scenes import periodic_drop, square_drop
from sphjax.engine import resume

DX = 1 / 20
STEPS, RECORDS, SNAPSHOT_EVERY = 200, 20, 4
FIELDS = ("position", "velocity", "acceleration", "density", "pressure", "time")


def _t_end():
    return STEPS * square_drop(dx=DX).scales.dt_stable


def _assert_same_state(a, b):
    for field in FIELDS:
        np.testing.assert_array_equal(np.asarray(getattr(a, field)), np.asarray(getattr(b, field)), err_msg=field)


def _assert_same_history(a: dict, b: dict, n: int | None = None):
    assert set(a) == set(b)
    for key in a:
        np.testing.assert_array_equal(a[key][slice(n)], b[key][slice(n)], err_msg=key)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run, written to a file: (Result, path)."""
    path = tmp_path_factory.mktemp("ref") / "ref.h5"
    result = sphjax.simulate(square_drop(dx=DX), _t_end(), n_records=RECORDS, out=path,
                             snapshot_every=SNAPSHOT_EVERY)
    assert result.stats["rebuilds"] > 0  # the restart has to get the neighbour list right
    return result, path


CHILD = textwrap.dedent("""
    import sys, time
    from sphjax import cli, io
    flush = io.ResultWriter.flush
    def slow_flush(self):  # slow the run down so that the parent can kill it part way
        was_open = self._file is not None
        flush(self)
        if was_open:
            time.sleep(0.15)
    io.ResultWriter.flush = slow_flush
    sys.exit(cli.main(["run", "square-drop", "--set", "dx=1/20", "--t-end", sys.argv[2], "--records", "{records}",
                       "--out", sys.argv[1], "--snapshot-every", "{every}", "--quiet"]))
""").format(records=RECORDS, every=SNAPSHOT_EVERY)


def _rows_when_readable(path) -> int | None:
    """History length, or None while the writer holds the file (HDF5 locks it) or it does not exist."""
    try:
        with h5py.File(path, "r") as f:
            return f["history/t"].shape[0] if "history/t" in f else 0
    except (OSError, KeyError):
        return None


@pytest.fixture(scope="module")
def killed_file(tmp_path_factory):
    """A file left by a `sphjax run` killed with SIGKILL after at least 8 records (of 21)."""
    path = tmp_path_factory.mktemp("killed") / "run.h5"
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(path), repr(_t_end())],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 600
    try:
        while True:
            if proc.poll() is not None:
                out, err = proc.communicate()
                pytest.fail(f"the run ended before it was killed (status {proc.returncode}):\n{out}\n{err}")
            assert time.monotonic() < deadline, "the run did not get far enough"
            try:
                f = h5py.File(path, "r")  # while we hold it, the writer cannot be half-way through a write
            except (OSError, FileNotFoundError):
                time.sleep(0.02)
                continue
            try:
                rows = f["history/t"].shape[0] if "history/t" in f else 0
                if rows >= 8:
                    proc.send_signal(signal.SIGKILL)
                    proc.wait()
                    break
            finally:
                f.close()
            time.sleep(0.02)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == -signal.SIGKILL
    return path


@pytest.mark.slow
def test_killed_file_is_readable_up_to_its_last_chunk(killed_file, reference):
    ref, ref_path = reference
    data = io.read_result(killed_file)
    rows = len(data["history"]["t"])
    assert 8 <= rows < RECORDS + 1
    assert data["scene"]["status"] == "running"  # it never finished
    _assert_same_history(data["history"], ref.history, rows)  # what it wrote is the run's own
    checkpoint = io.read_checkpoint(killed_file)
    assert checkpoint["meta"]["n_rows"] in (rows, rows - 1)  # a row may precede its checkpoint
    assert not killed_file.with_suffix(".png").exists()


@pytest.mark.slow
def test_resume_matches_the_uninterrupted_run(killed_file, reference, tmp_path):
    ref, ref_path = reference
    copy = tmp_path / "copy.h5"
    shutil.copy(killed_file, copy)
    result = resume(killed_file)
    _assert_same_state(result.state, ref.state)
    _assert_same_history(result.history, ref.history)
    assert result.stats["steps"] == ref.stats["steps"] == STEPS
    assert result.stats["rebuilds"] == ref.stats["rebuilds"]
    # the resumed file is the uninterrupted run's file
    a, b = io.read_result(killed_file), io.read_result(ref_path)
    _assert_same_history(a["history"], b["history"])
    assert [s["time"] for s in a["snapshots"]] == [s["time"] for s in b["snapshots"]]
    assert len(a["snapshots"]) == RECORDS // SNAPSHOT_EVERY
    for sa, sb in zip(a["snapshots"], b["snapshots"]):
        np.testing.assert_array_equal(sa["position"], sb["position"])
        np.testing.assert_array_equal(sa["acceleration"], sb["acceleration"])
    assert a["scene"]["status"] == "finished"
    assert killed_file.with_suffix(".xdmf").is_file()
    # and so does the command line, on a second copy of the killed file
    assert cli.main(["run", "--resume", str(copy), "--quiet"]) == 0
    state, _ = io.read_snapshot(copy)
    _assert_same_state(state, ref.state)
    assert copy.with_suffix(".png").is_file()


def test_resume_to_a_later_t_end(reference, tmp_path):
    ref, _ = reference
    scene = square_drop(dx=DX)
    half = tmp_path / "half.h5"
    first = sphjax.simulate(scene, _t_end() / 2, n_records=RECORDS // 2, out=half, snapshot_every=SNAPSHOT_EVERY)
    assert first.stats["steps"] == STEPS // 2 and first.stats["steps_per_record"] == ref.stats["steps_per_record"]
    nothing = resume(half)  # finished: nothing left to do
    _assert_same_state(nothing.state, first.state)
    longer = resume(half, t_end=_t_end())  # same steps per chunk: the uninterrupted run to t_end
    _assert_same_state(longer.state, ref.state)
    _assert_same_history(longer.history, ref.history)
    assert io.read_result_meta(half)["run"]["t_end"] == _t_end()


def test_resume_refuses_files_it_cannot_continue(reference, tmp_path):
    ref, ref_path = reference
    plain = tmp_path / "plain.h5"
    io.write_result(plain, ref)
    with pytest.raises(ValueError, match="no run plan"):
        resume(plain)
    with pytest.raises(ValueError, match="no such file"):
        resume(tmp_path / "missing.h5")
    extra = tmp_path / "extra.h5"
    scene = periodic_drop(dx=DX)
    sphjax.simulate(scene, 2 * float(scene.params.dt), n_records=2, out=extra,
                    observables={"dp": sphjax.observables.laplace_jump})
    with pytest.raises(ValueError, match=r"observables: the file records \['dp'\]"):
        resume(extra, t_end=4 * float(scene.params.dt))
    code = None
    try:
        cli.main(["run", "--resume", str(plain)])
    except SystemExit as e:
        code = e.code
    assert code == 2


# ----------------------------------------------------------------------------- reproducibility


def test_same_scene_gives_bit_identical_runs(tmp_path):
    runs = [sphjax.simulate(periodic_drop(dx=DX), 50 * periodic_drop(dx=DX).scales.dt_stable, n_records=5,
                            out=tmp_path / f"run{k}.h5") for k in range(2)]
    _assert_same_state(runs[0].state, runs[1].state)
    _assert_same_history(runs[0].history, runs[1].history)
    meta = io.read_result_meta(tmp_path / "run0.h5")
    assert meta["seed"] is None and "no random numbers" in meta["randomness"]
    assert {"python", "sphjax", "jax", "jaxlib", "jax_md", "numpy", "h5py"} <= set(meta["versions"])
    assert meta["platform"]["x64"] is True
    assert meta["run"]["steps_per_chunk"] == 10 and meta["run"]["seed"] is None
    np.testing.assert_array_equal(meta["params"]["sigma"], np.asarray(runs[0].scene.params.sigma))
    assert meta["kwargs"]["dx"] == DX and meta["status"] == "finished"
