"""HDF5 / XDMF output and reading back (sphjax.io), and the plotting helpers (sphjax.plotting)."""
import warnings
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

import sphjax
from sphjax import io, plotting
from sphjax.scenes import periodic_drop

T_END = 0.02


@pytest.fixture(scope="module")
def result():
    return sphjax.simulate(periodic_drop(dx=1 / 20), T_END, progress=False)


@pytest.fixture(scope="module")
def h5file(result, tmp_path_factory):
    path = tmp_path_factory.mktemp("io") / "drop.h5"
    io.write_result(path, result, snapshots=[result.scene.state])
    return path


def test_round_trip(result, h5file):
    data = io.read_result(h5file)
    assert set(data["history"]) == set(result.history)
    for key, values in result.history.items():
        np.testing.assert_array_equal(data["history"][key], values)
    assert len(data["snapshots"]) == 2  # the given initial state, then the final one
    assert data["snapshots"][0]["time"] == 0.0
    final = data["snapshots"][-1]
    np.testing.assert_array_equal(final["position"], np.asarray(result.state.position))
    np.testing.assert_array_equal(final["phase"], np.asarray(result.scene.particles.phase))
    assert final["time"] == pytest.approx(float(result.state.time))
    meta = data["scene"]
    assert meta["name"] == "periodic_drop"
    assert meta["kwargs"] == {"dx": 1 / 20}
    assert meta["sphjax_version"] == sphjax.__version__
    assert meta["model"]["domain"]["periodic"] == [True, True]
    assert meta["stats"]["steps"] == result.stats["steps"]
    np.testing.assert_array_equal(data["particles"]["mass"], np.asarray(result.scene.particles.mass))


def test_scene_from_file_reproduces_scene(result, h5file):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = io.scene_from_file(h5file)
    assert scene.particles.n == result.scene.particles.n
    assert scene.model == result.scene.model
    for name in ("sigma", "rho0", "eta", "p0", "chi", "gravity", "dt"):
        np.testing.assert_array_equal(np.asarray(getattr(scene.params, name)),
                                      np.asarray(getattr(result.scene.params, name)))


def test_last_state(result, h5file):
    state = io.last_state(h5file)
    np.testing.assert_array_equal(np.asarray(state.velocity), np.asarray(result.state.velocity))
    np.testing.assert_array_equal(np.asarray(state.pressure), np.asarray(result.state.pressure))
    assert not np.asarray(state.acceleration).any()
    assert float(state.time) == pytest.approx(float(result.state.time))
    assert state.position.dtype == result.state.position.dtype


def test_xdmf_references_existing_datasets(h5file):
    root = ET.parse(h5file.with_suffix(".xdmf")).getroot()
    collection = root.find("Domain/Grid")
    assert collection.get("CollectionType") == "Temporal"
    grids = collection.findall("Grid")
    assert len(grids) == 2
    assert float(grids[0].find("Time").get("Value")) == 0.0
    with h5py.File(h5file, "r") as f:
        for grid in grids:
            assert grid.find("Topology").get("TopologyType") == "Polyvertex"
            assert grid.find("Geometry").get("GeometryType") == "XY"
            names = {a.get("Name") for a in grid.findall("Attribute")}
            assert names == {"velocity", "density", "pressure", "phase"}
            for item in grid.iter("DataItem"):
                filename, dataset = item.text.strip().split(":")
                assert filename == h5file.name
                shape = tuple(int(d) for d in item.get("Dimensions").split())
                assert f[dataset].shape == shape


def test_result_writer_is_readable_before_close(result, tmp_path):
    path = tmp_path / "chunks.h5"
    writer = io.ResultWriter(path, result.scene)
    rows = [{k: v[i] for k, v in result.history.items()} for i in (0, 1)]
    writer.append(rows[0], result.scene.state)
    writer.append(rows[1])
    with h5py.File(path, "r") as f:
        assert f["history/t"].shape == (2,)
        assert f["history/kinetic_energy"].shape == (2, 2)
    data = io.read_result(path)
    np.testing.assert_array_equal(data["history"]["min_pressure"], result.history["min_pressure"][:2])
    assert len(data["snapshots"]) == 1
    writer.append(rows[1], result.state)
    writer.close()
    assert len(io.read_result(path)["snapshots"]) == 2
    assert len(ET.parse(path.with_suffix(".xdmf")).getroot().find("Domain/Grid")) == 2


def test_result_writer_rejects_changing_keys(result, tmp_path):
    writer = io.ResultWriter(tmp_path / "bad.h5", result.scene)
    writer.append({"t": 0.0, "max_speed": 0.0})
    with pytest.raises(ValueError, match="history keys"):
        writer.append({"t": 1.0})
    writer.close()


def test_last_state_without_snapshot(result, tmp_path):
    io.ResultWriter(tmp_path / "empty.h5", result.scene).close()
    with pytest.raises(ValueError, match="no snapshot"):
        io.last_state(tmp_path / "empty.h5")


# ----------------------------------------------------------------------------- plotting


def test_arrow_subset_is_bounded():
    assert len(plotting.arrow_subset(10)) == 10
    assert len(plotting.arrow_subset(100_000)) <= plotting.MAX_ARROWS
    assert len(plotting.arrow_subset(100_000, max_arrows=7)) <= 7


def test_plot_particles_and_history(result):
    ax = plotting.plot_particles(result.state, result.scene)
    assert ax.get_aspect() == 1.0
    assert len(ax.collections) >= 3  # two phases and the arrows
    ax = plotting.plot_history(result.history)
    assert ax.get_yscale() == "log"
    assert len(ax.lines) == 2


def test_save_snapshot_png(result, tmp_path):
    path = plotting.save_snapshot_png(tmp_path / "s.png", result.state, result.scene, title="drop",
                                      history=result.history)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
