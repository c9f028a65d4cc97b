"""The ``sphjax`` command line (sphjax.cli)."""
import contextlib
import io as _io
import types

import h5py
import pytest

from sphjax import cli


@pytest.fixture(scope="module")
def run_output(tmp_path_factory):
    """One small CLI run shared by the tests: (exit status, stdout, path of the .h5)."""
    path = tmp_path_factory.mktemp("cli") / "x.h5"
    out = _io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli.main(["run", "periodic-drop", "--set", "dx=1/20", "--t-end", "0.02",
                           "--out", str(path), "--quiet"])
    return status, out.getvalue(), path


def test_scenes_lists_periodic_drop(capsys):
    assert cli.main(["scenes"]) == 0
    out = capsys.readouterr().out
    assert "periodic-drop" in out and "square-drop" in out
    assert "parameters:" in out
    assert "radius=0.25" in out and "h_factor=1.0" in out  # the defaults, from the builder's signature
    assert "contact_line='smooth_image'" in out


@pytest.mark.slow
def test_run_writes_files_and_summary(run_output):
    status, out, path = run_output
    assert status == 0
    assert any("Laplace" in line for line in out.splitlines())
    assert "particles" in out and "wall time" in out
    assert path.is_file() and path.with_suffix(".png").is_file() and path.with_suffix(".xdmf").is_file()
    with h5py.File(path, "r") as f:
        assert f["scene"].attrs["name"] == "periodic_drop"
        assert len(f["snapshots"]) == 1


@pytest.mark.slow
def test_plot_writes_png(run_output, tmp_path, capsys):
    _, _, path = run_output
    png = tmp_path / "p.png"
    assert cli.main(["plot", str(path), "--out", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert cli.main(["plot", str(path)]) == 0
    assert path.with_suffix(".png").is_file()


def _exit_status(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(argv)
    return exc.value.code, capsys.readouterr().err


@pytest.mark.parametrize("argv, needle", [
    (["run", "periodic-drop", "--set", "dxx=0.1"], "did you mean 'dx'?"),
    (["run", "no-such-scene"], "no-such-scene"),
    (["run", "periodic-drop", "--set", "dx"], "name=value"),
    (["run", "periodic-drop", "--set", "dx=abc"], "dx='abc'"),
    (["run", "periodic-drop", "--set", "dx=-1"], "dx"),
    (["run", "periodic-drop", "--t-end", "-1"], "t-end"),
    (["plot", "does-not-exist.h5"], "does-not-exist.h5"),
])
def test_usage_errors_exit_2_with_one_line(argv, needle, capsys):
    code, err = _exit_status(argv, capsys)
    assert code == 2
    assert needle in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("text, value", [("0.025", 0.025), ("1/40", 0.025), ("-1/2*3", -1.5),
                                         ("float32", "float32"), ("None", None), ("True", True),
                                         ("(0, -1)", (0, -1)), ("[1/2, 3]", [0.5, 3]),
                                         ("__import__('os')", "__import__('os')"), ("1/0", "1/0")])
def test_parse_value(text, value):
    assert cli.parse_value(text) == value


def test_summaries_registry(monkeypatch):
    fake = types.SimpleNamespace(scene=types.SimpleNamespace(info={"name": "sessile_drop"}))
    monkeypatch.setitem(cli.SUMMARIES, "sessile-drop", lambda result: ["contact angle ok"])
    assert cli.summary_lines(fake) == ["contact angle ok"]
