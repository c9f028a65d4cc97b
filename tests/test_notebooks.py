"""The notebooks run top to bottom at reduced size (SPHJAX_NOTEBOOK_SIZE=small), and what they
compute holds at that size.

Each test executes one notebook with nbclient, with one cell appended that prints the
notebook's results as JSON (the notebook's own variables, read where the notebook left them),
and asserts on those numbers. The reduced size runs a fraction of a time unit, so the
assertions are what holds on the way to equilibrium: conservation, the direction in which the
wall tensions move the contact line (the sign of Young's law), the agreement of the notebook's
derivative methods with each other, the direction of the calibration step; the converged
numbers of the full size are in experiments/README.md.

The kernel runs without ``JAX_ENABLE_X64``: a notebook that builds float64 scenes must switch
x64 on itself, as a user's session would have to.

Needs nbclient, nbformat and ipykernel (the dev extra); skipped without them.
"""
import json
import math
import pathlib

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS = pathlib.Path(__file__).resolve().parents[1] / "notebooks"
MARK = "NOTEBOOK-RESULTS "


def run_notebook(name, probe, monkeypatch, tmp_path):
    """Execute ``notebooks/<name>.ipynb`` at the small size with a last cell that prints
    ``json.dumps(<probe>)``; return the parsed dict. ``probe`` is a Python expression in the
    notebook's namespace."""
    monkeypatch.setenv("SPHJAX_NOTEBOOK_SIZE", "small")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("JAX_ENABLE_X64", raising=False)  # a notebook enables float64 itself, as a user's would
    nb = nbformat.read(NOTEBOOKS / f"{name}.ipynb", as_version=4)
    assert "SPHJAX_NOTEBOOK_SIZE" in nb.cells[1].source  # the parameter cell comes first
    nb.cells.append(nbformat.v4.new_code_cell(f"import json as _json\nprint({MARK!r} + _json.dumps({probe}))"))
    client = nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                                     resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any("small" in o.get("text", "") for o in outputs)  # it ran at the small size
    text = "".join(o.get("text", "") for o in nb.cells[-1].get("outputs", []))
    return json.loads(text[text.index(MARK) + len(MARK):])


QUICKSTART = """dict(
    young=scene.info['young_angle'], area=scene.info['area'], n_drop=scene.info['n_drop'], dx=DX,
    dt=float(scene.params.dt), t_end=T_END, t_final=float(result.state.time), steps=int(result.stats['steps']),
    cap_height=cap['height'], cap_base=2 * cap['half_width'],
    height=[float(v) for v in h['drop_height']], base=[float(v) for v in h['base_width']],
    angle=[float(v) for v in h['contact_angle']], ke=[float(v) for v in h['kinetic_energy'][:, 0]],
    mass_drop=float(np.sum(np.asarray(scene.particles.mass)[np.asarray(scene.particles.phase) == 0])),
    rho0_drop=float(scene.params.rho0[0]),
    area_final=float(np.sum((np.asarray(scene.particles.mass) / np.asarray(result.state.density))[
        np.asarray(scene.particles.phase) == 0])))"""


@pytest.mark.slow
def test_quickstart(monkeypatch, tmp_path):
    """The quickstart's 90° drop (σ¹ʷ = σ²ʷ = 0) at Δx = 1/10, t = 0.2: the run reaches T_END in
    T_END/dt steps; the theory it compares with is the circular cap of the drop's area at 90°
    (a semicircle: height = base/2 = √(2A/π)); the drop keeps its area to 1 % (mass is exact, the
    density varies by δ = 1 % by design); it starts at rest and moves (kinetic energy > 0); the
    rectangle 1 × 0.5 rounds towards the cap: its height grows from 0.5 towards the cap's 0.564
    and stays below it (overshoot needs more than 0.2 time units), the base stays within a
    spacing of the start's 1.0."""
    r = run_notebook("quickstart", QUICKSTART, monkeypatch, tmp_path)
    assert r["young"] == pytest.approx(90.0)
    assert r["t_final"] == pytest.approx(r["t_end"], abs=r["dt"])
    assert r["steps"] == round(r["t_end"] / r["dt"])
    radius = math.sqrt(2 * r["area"] / math.pi)
    assert r["cap_height"] == pytest.approx(radius, rel=1e-9)
    assert r["cap_base"] == pytest.approx(2 * radius, rel=1e-9)
    assert r["area"] == pytest.approx(r["n_drop"] * r["dx"] ** 2)
    assert r["area_final"] == pytest.approx(r["area"], rel=0.01)
    assert r["ke"][0] == 0.0 and max(r["ke"]) > 0.0
    assert r["height"][0] == pytest.approx(0.5, abs=1e-9)
    assert 0.5 < r["height"][-1] < r["cap_height"]
    assert r["base"][-1] == pytest.approx(1.0, abs=r["dx"])


SWEEP = """dict(
    s1w=[float(v) for v in s1w], s2w=[float(v) for v in s2w], young=[float(v) for v in young],
    angle=[float(v) for v in angle], t_end=T_END, t=[float(v) for v in t],
    final=[float(v) for v in res.history['contact_angle'][:, -1]],
    start=[float(v) for v in res.history['contact_angle'][:, 0]],
    single=float(sphjax.simulate(scene.replace(params=scene.params.replace(
        sigma_1w=float(s1w[1]), sigma_2w=float(s2w[1]))), T_END, n_records=N_RECORDS,
        progress=False).history['contact_angle'][-1]))"""


@pytest.mark.validation
@pytest.mark.slow
def test_sigma_sweep(monkeypatch, tmp_path):
    """The sweep's 2 × 2 grid of (σ¹ʷ, σ²ʷ) ∈ {0.3, 0.6}² at Δx = 1/10, t = 0.1: the Young angles
    it compares with are arccos(σ²ʷ − σ¹ʷ) (90° on the diagonal, 107.5° and 72.5° off it); one
    member of the batch equals its own `simulate` run (the notebook's claim: the sweep is a
    vmapped batch of independent runs; to 1e-9°, round-off of a different reduction order);
    all members start from the same rectangle (same angle at t = 0); and the wall tensions
    already move the contact line the way Young's law says: after 0.1 time units the member
    with σ¹ʷ > σ²ʷ (non-wetting, Young 107.5°) reads a larger angle than the one with
    σ¹ʷ < σ²ʷ (wetting, 72.5°), and the two equal-tension members (90°) lie between them
    (measured 55.38° > 55.21°, 55.19° > 55.08°, the rectangle's angle rising from 45.9°: the
    order, not the size, is what 0.1 time units can show; round-off is 10⁻¹⁰ of the gaps).
    A flipped sign of the fluid–wall stress reverses the order."""
    r = run_notebook("sigma_sweep", SWEEP, monkeypatch, tmp_path)
    for a, b, y in zip(r["s1w"], r["s2w"], r["young"]):
        assert y == pytest.approx(math.degrees(math.acos(b - a)), abs=1e-9)
    assert r["final"][1] == pytest.approx(r["single"], abs=1e-9)
    assert max(r["start"]) - min(r["start"]) < 1e-9
    members = {(round(a, 2), round(b, 2)): v for a, b, v in zip(r["s1w"], r["s2w"], r["final"])}
    non_wetting, wetting = members[(0.6, 0.3)], members[(0.3, 0.6)]
    assert non_wetting > members[(0.3, 0.3)] > wetting
    assert non_wetting > members[(0.6, 0.6)] > wetting


CALIBRATION = """dict(
    g_f=g_f, g_r=g_r, g_d=g_d, g_e=g_e, a_f=a_f, a_r=a_r, a_d=a_d, a_e=a_e, young_rate=young_rate,
    fits={str(k): dict(values=[float(v) for v in f.history['values']['sigma_1w']],
                       angle=[float(v) for v in f.history['angle']], young=f.young['sigma_1w'],
                       value=f.value['sigma_1w'])
          for k, f in fits.items()})"""


@pytest.mark.validation
@pytest.mark.slow
def test_calibration(monkeypatch, tmp_path):
    """The calibration notebook at Δx = 1/10 with a 0.1-unit window from σ¹ʷ = σ²ʷ = 1:
    forward and reverse autodiff of the window agree to round-off (1e-8), central differences of
    the same procedure (step 1e-4) agree with them to 1 % (the step's truncation error; 1e-4
    relative at step 1e-6 in test_sensitivity.py); the notebook's Young slope is 180/π °/σ (90°)
    and Young's σ¹ʷ for 60° is 0.5; the calibration's first step is the Gauss–Newton step
    (θ* − θ)/(dθ/dσ¹ʷ) with the slope it was given, clipped to 0.25.

    What the small size cannot show: a 0.1-unit window from the start is the transient of a
    rectangle, whose derivative has neither Young's size nor (here) its sign, so the step goes
    the way that slope says, not towards Young's σ. Young's sign and size are asserted on an
    equilibrated drop in test_young_law.py; the converged calibration at full size is in
    experiments/README.md."""
    r = run_notebook("calibration", CALIBRATION, monkeypatch, tmp_path)
    assert r["young_rate"] == pytest.approx(180 / math.pi)
    assert r["a_r"] == pytest.approx(r["a_f"], rel=1e-12) and r["a_d"] == pytest.approx(r["a_f"], rel=1e-12)
    for name in ("sigma_1w", "sigma_2w"):
        assert r["g_r"][name] == pytest.approx(r["g_f"][name], rel=1e-8, abs=1e-10)
        assert r["g_d"][name] == pytest.approx(r["g_f"][name], rel=1e-2, abs=1e-6)
    fit = r["fits"]["60.0"]
    assert fit["young"] == pytest.approx(0.5)
    assert fit["values"][0] == pytest.approx(1.0)
    step = fit["values"][1] - fit["values"][0]
    newton = (60.0 - fit["angle"][0]) / r["g_f"]["sigma_1w"]
    assert step == pytest.approx(math.copysign(min(abs(newton), 0.25), newton), rel=1e-9), (step, newton, r)
