"""HDF5 / XDMF output and reading back (sphjax.io), and the plotting helpers (sphjax.plotting)."""
import dataclasses
import inspect
import json
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

import sphjax
from sphjax import geometry, io, plotting, scenes
from sphjax.io.files import dataclass_from_dict, to_json
from sphjax.model import Model
from sphjax.scenes import periodic_drop, sessile_drop, square_drop
from sphjax.engine import resume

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
    assert meta["kwargs"]["dx"] == 1 / 20  # every keyword of the builder, the defaults included
    assert set(meta["kwargs"]) == set(inspect.signature(sphjax.scenes.periodic_drop).parameters)
    assert meta["sphjax_version"] == sphjax.__version__
    assert meta["model"]["domain"]["periodic"] == [True, True]
    assert meta["stats"]["steps"] == result.stats["steps"]
    np.testing.assert_array_equal(data["particles"]["mass"], np.asarray(result.scene.particles.mass))


def _assert_same_arrays(a, b):
    """Every field of two dataclasses of arrays (State, Particles, Params): same values and dtype."""
    for field in dataclasses.fields(a):
        x, y = np.asarray(getattr(a, field.name)), np.asarray(getattr(b, field.name))
        assert x.dtype == y.dtype and x.shape == y.shape, field.name
        np.testing.assert_array_equal(x, y, err_msg=field.name)


def _assert_same_scene(scene, original):
    for name in ("state", "particles", "params"):
        _assert_same_arrays(getattr(scene, name), getattr(original, name))
    assert scene.model == original.model and hash(scene.model) == hash(original.model)
    assert scene.walls == original.walls and scene.scales == original.scales
    assert scene.observables == original.observables


def test_scene_from_file_reproduces_scene(result, h5file):
    scene = io.scene_from_file(h5file)
    _assert_same_scene(scene, result.scene)
    assert scene.walls is None and scene.info["name"] == "periodic_drop"


def test_scene_from_file_of_a_wall_scene(tmp_path):
    original = sessile_drop(dx=1 / 20, sigma_1w=0.5, sigma_2w=1.0)
    io.ResultWriter(tmp_path / "sessile.h5", original).close()
    scene = io.scene_from_file(tmp_path / "sessile.h5")
    _assert_same_scene(scene, original)
    assert len(geometry.components(scene.walls)) == 2
    assert scene.observables == ("contact_angle", "drop_height", "base_width")
    assert scene.info["young_angle"] == pytest.approx(original.info["young_angle"])


def test_scene_from_file_of_a_disc_wall(tmp_path):
    """A fibre (Disc) with ring walls of weights ≠ 1 reads back as the same Disc and weights."""
    original = scenes.scene_from_geometry(box=((0.0, 0.0), (1.5, 1.5)), dx=1 / 20, periodic=(True, True),
                                          walls=geometry.Disc((0.75, 0.75), 0.25),
                                          phases=(geometry.Disc((0.75, 1.0), 0.25),),
                                          sigma={"sigma_12": 1.0, "sigma_1w": 0.5, "sigma_2w": 1.0})
    io.ResultWriter(tmp_path / "fibre.h5", original).close()
    scene = io.scene_from_file(tmp_path / "fibre.h5")
    _assert_same_scene(scene, original)
    assert isinstance(scene.walls, geometry.Disc) and np.ptp(np.asarray(scene.particles.wall_weight)) > 0


def test_scene_from_file_of_a_file_with_the_former_walls(tmp_path):
    """A file written before shapes and wall weights: walls {"planes": [...]}, no
    /particles/wall_weight. It reads back as the union of its planes, weights ones."""
    original = sessile_drop(dx=1 / 20)
    path = tmp_path / "former.h5"
    io.ResultWriter(path, original).close()
    planes = [{"point": list(p.point), "normal": list(p.normal)} for p in geometry.components(original.walls)]
    with h5py.File(path, "a") as f:
        f["scene"].attrs["walls"] = json.dumps({"planes": planes})
        del f["particles/wall_weight"]
    scene = io.scene_from_file(path)
    _assert_same_scene(scene, original)
    assert np.asarray(scene.particles.wall_weight).dtype == np.asarray(original.particles.mass).dtype


def test_scene_from_file_refuses_files_without_the_scene(result, tmp_path):
    path = tmp_path / "old.h5"
    io.write_result(path, result)
    with h5py.File(path, "a") as f:
        del f["scene/state"]  # as written before the scene was stored
    with pytest.raises(ValueError, match="stores no scene arrays"):
        io.scene_from_file(path)


def test_model_round_trip_is_generic():
    model = periodic_drop(dx=1 / 20).model
    back = dataclass_from_dict(Model, json.loads(to_json(dataclasses.asdict(model))))
    assert back == model and isinstance(back.domain.periodic, tuple)
    with pytest.raises(ValueError, match=r"Model has no field\(s\) \['wall_colour'\]"):
        dataclass_from_dict(Model, dict(dataclasses.asdict(model), wall_colour="red"))


@pytest.mark.slow
def test_resume_does_not_call_the_builder(tmp_path, monkeypatch):
    """A resumed run takes its scene from the file: a builder default changed after the file was
    written (here chi_factor, which changes χ) does not change it, bit for bit."""
    scene = square_drop(dx=1 / 20)
    t_end = 40 * float(scene.params.dt)
    reference = sphjax.simulate(scene, t_end, n_records=4)
    half = tmp_path / "half.h5"
    sphjax.simulate(scene, t_end / 2, n_records=2, out=half)

    def changed_default(**kwargs):
        return square_drop(**{"chi_factor": 8.0, **kwargs})

    monkeypatch.setitem(scenes.SCENES, "square-drop", changed_default)
    monkeypatch.setattr(scenes, "square_drop", changed_default)
    assert float(scenes.get("square_drop")(dx=1 / 20).params.chi) != float(scene.params.chi)
    resumed = resume(half, t_end=t_end)
    for field in ("position", "velocity", "acceleration", "density", "pressure", "time"):
        np.testing.assert_array_equal(np.asarray(getattr(resumed.state, field)),
                                      np.asarray(getattr(reference.state, field)), err_msg=field)
    for key in reference.history:
        np.testing.assert_array_equal(resumed.history[key], reference.history[key], err_msg=key)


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
