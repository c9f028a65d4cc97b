"""sphjax.sweep (sphjax.derivatives.batching): members equal single runs, parameter validation, sharded == unsharded."""
import json
import os
import subprocess
import sys
import textwrap

import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.derivatives.batching import batch_params, sweep

T_END = 0.2  # 240 steps of the small sessile drop: short enough for CI


def small_scene(**kw):
    return sphjax.scenes.sessile_drop(dx=1 / 15, box_width=2.0, box_height=1.0, **kw)


@pytest.fixture(scope="module")
def swept():
    scene = small_scene()
    values = [0.0, 0.4]
    return scene, values, sweep(scene, T_END, n_records=3, sigma_1w=jnp.asarray(values))


@pytest.mark.slow
def test_batched_shapes(swept):
    scene, values, res = swept
    B, N = len(values), scene.particles.n
    assert res.state.position.shape == (B, N, 2)
    assert res.state.time.shape == (B,)
    for key, arr in res.history.items():
        assert arr.shape[:2] == (B, 4), key  # t = 0 and three records
    assert res.history["kinetic_energy"].shape == (B, 4, 2)
    assert "contact_angle" in res.history  # the scene's own observables are recorded too
    np.testing.assert_allclose(np.asarray(res.scene.params.sigma_1w), values)
    assert res.stats["batch_size"] == B


@pytest.mark.slow
def test_members_equal_single_runs(swept):
    scene, values, res = swept
    for i, s in enumerate(values):
        single = sphjax.simulate(scene.replace(params=scene.params.replace(sigma_1w=s)), T_END, n_records=3)
        assert single.stats["steps"] == res.stats["steps"]
        assert single.stats["steps_per_record"] == res.stats["steps_per_record"]
        assert single.stats["rebuilds"] == res.stats["rebuilds"][i]
        for field in ("position", "velocity", "acceleration", "density", "pressure", "time"):
            a, b = np.asarray(getattr(single.state, field)), np.asarray(getattr(res.state, field))[i]
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-11 * max(1.0, np.abs(a).max()), err_msg=field)
        for key, arr in single.history.items():
            np.testing.assert_allclose(res.history[key][i], arr, rtol=1e-9, atol=1e-11, err_msg=key)


@pytest.mark.slow
def test_members_differ(swept):
    _, _, res = swept
    assert np.abs(res.state.position[0] - res.state.position[1]).max() > 1e-6


def test_batch_params_several_names():
    scene = small_scene()
    pb, B = batch_params(scene.params, sigma_1w=[0.1, 0.2, 0.3], sigma_2w=[0.3, 0.2, 0.1])
    assert B == 3
    np.testing.assert_allclose(np.asarray(pb.sigma_1w), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(np.asarray(pb.sigma[:, 2, 0]), [0.1, 0.2, 0.3])  # symmetric
    np.testing.assert_allclose(np.asarray(pb.sigma_2w), [0.3, 0.2, 0.1])
    assert pb.rho0.shape == (3, 2) and pb.dt.shape == (3,)


@pytest.mark.parametrize("kwargs, match", [
    ({}, "at least one"),
    ({"sigma_1w": [0.1, 0.2], "sigma_2w": [0.1]}, "same length"),
    ({"dt": [1e-4, 2e-4]}, "dt cannot be batched"),
    ({"sigma_1x": [0.1]}, "sigma_1x"),
    ({"viscosity": [0.1]}, "unknown parameter 'viscosity'"),
    ({"sigma_1w": 0.3}, "leading batch axis"),
    ({"eta": [0.1, 0.2]}, r"shape \[B, 2\]"),
    ({"sigma_1w": [0.1, -0.2]}, ">= 0"),
])
def test_bad_batches(kwargs, match):
    with pytest.raises(ValueError, match=match):
        sweep(small_scene(), T_END, **kwargs)


def test_member_needing_smaller_dt_is_refused():
    # σ¹² = 10 needs dt ≈ 5e-4 by the capillary criterion; the scene's dt (acoustic, 8.4e-4) is kept
    with pytest.raises(ValueError, match=r"member 1 \(sigma_12=10.0\).*capillary.*dt_factor"):
        sweep(small_scene(), T_END, sigma_12=[1.0, 10.0])


SHARDED = textwrap.dedent("""
    import json, sys
    import jax, jax.numpy as jnp, numpy as np
    jax.config.update("jax_enable_x64", True)
    import sphjax
    from sphjax.derivatives import sweep
    assert jax.device_count() == 2, jax.devices()
    scene = sphjax.scenes.sessile_drop(dx=1/15, box_width=2.0, box_height=1.0)
    values = jnp.asarray([0.0, 0.2, 0.4])              # 3 members on 2 devices: padded to 4
    sharded = sweep(scene, 0.1, n_records=2, sigma_1w=values)
    plain = sweep(scene, 0.1, n_records=2, sigma_1w=values, devices=1)
    out = {"devices": sharded.stats["devices"], "shape": list(sharded.state.position.shape),
           "sharding": str(sharded.state.position.sharding),
           "max_diff": max(float(np.abs(np.asarray(getattr(sharded.state, f)) - np.asarray(getattr(plain.state, f))).max())
                           for f in ("position", "velocity", "density", "pressure")),
           "hist_diff": max(float(np.nanmax(np.abs(sharded.history[k] - plain.history[k]))) for k in plain.history)}
    print("RESULT" + json.dumps(out))
""")


@pytest.mark.validation
@pytest.mark.slow
def test_sharded_sweep_equals_unsharded():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu")
    proc = subprocess.run([sys.executable, "-c", SHARDED], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT")][-1]
    out = json.loads(line[len("RESULT"):])
    assert len(out["devices"]) == 2
    assert out["shape"][0] == 3  # padding dropped
    assert out["max_diff"] <= 1e-12 and out["hist_diff"] <= 1e-10, out
