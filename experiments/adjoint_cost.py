"""Would a hand-written adjoint bring reverse mode to 4× the value run? (issue 4)

Reverse mode through a checkpointed rollout costs, per step, one value step (the forward pass
that stores the chunk carries), one replay (the chunk recomputed to reach each step) and the
VJP of the step (the step recomputed with its residuals, then its backward pass). Its floor is
therefore 2 + VJP/step. This script measures that ratio, in one process, every function
interleaved with the others, on the default sessile drop:

  pass    the momentum pair pass, the largest pair sum of a force evaluation,
              a_i m_i = Σ_j (A_i + A_j) F_ij x_ij + η̄_ij (s_i + s_j) F_ij (v_i − v_j),
          with A = V²(−p I + Π), s = V² (`forces.stress_pair_force` + `viscous_pair_force`):
          its value, its VJP by JAX's autodiff, and its VJP written by hand (`momentum_vjp`),
          whose backward pass recomputes the pair geometry instead of storing pair residuals
          and reads every "j side" term from the row of j (the list is symmetric), so it has
          no scatter-add;
  step    one `integrate.verlet_step` and its VJP (autodiff), in float64 and in float32
          (a float32 adjoint along a float64 trajectory would be the cheapest variant);
  carry   the bytes of one step's carry (state and neighbour list): what skipping the replay,
          keeping every step's carry, would hold through 10⁴ steps.

"vjp" is the forward pass that keeps the residuals plus the backward pass, in one jit;
"backward" is the backward pass alone, applied to residuals computed beforehand.

    python experiments/adjoint_cost.py            # -> results/adjoint_cost.json
"""
from __future__ import annotations

import pathlib

import jax
import jax.numpy as jnp

import sphjax
from sphjax import kernels
from sphjax.engine import rollout
from sphjax.neighbours import pair_geometry
from sphjax.physics.forces import stress_pair_force, viscous_pair_force
from sphjax.engine import prepare

from _machine import machine_info, timer, write_results

jax.config.update("jax_enable_x64", True)
RESULTS = pathlib.Path(__file__).parent / "results"


def quintic_dfdr_over_r(r, h: float, dim: int):
    """(dF/dr)/r for F = (1/r) dW/dr of the quintic spline: with F = α/h² p(q)/q,
    p = −5a⁴ + 30b⁴ − 75c⁴ and p' = 20a³ − 120b³ + 300c³, dF/dr = α/h³ (p' q − p)/q²; the
    limit r → 0 is finite (F is even in r) and multiplies x_ij = 0 there."""
    q = r / h
    small = q < 1e-6
    qs = jnp.where(small, 1.0, q)
    a, b, c = kernels._pieces(qs)
    p = -5.0 * a**4 + 30.0 * b**4 - 75.0 * c**4
    dp = 20.0 * a**3 - 120.0 * b**3 + 300.0 * c**3
    dfdr = kernels.quintic_normalisation(dim, h) / h**3 * (dp * qs - p) / qs**2
    return jnp.where(small, 0.0, dfdr / (qs * h))


def momentum_pass(model, nbrs):
    """``f(x, A, v, s, eta, is_wall) -> [N, d]``: the momentum pair sum through the library's terms."""
    def f(x, A, v, s, eta, is_wall):
        pairs = pair_geometry(x, nbrs, model)
        volume = jnp.sqrt(s)
        stress = A / s[:, None, None]
        return pairs.sum(stress_pair_force(pairs, stress, volume)
                         + viscous_pair_force(pairs, v, volume, eta, is_wall))
    return f


def momentum_vjp(model, nbrs, forward):
    """`forward` with a hand-written VJP. With λ the cotangent of the pair sum, g = F x_ij,
    η̄_ij (= η_i for a wall j, else the harmonic mean) and c_ij = η̄_ij (s_i + s_j) F_ij:

        Ā_i = Σ_j (λ_i − λ_j) g_ijᵀ
        v̄_i = λ_i Σ_j c_ij − Σ_j c_ji λ_j
        s̄_i = Σ_j F_ij [η̄_ij λ_i·v_ij − η̄_ji λ_j·v_ij]
        η̄-bar_i through ∂η̄_ij/∂η_i (1 for a wall j, 2η_j²/(η_i + η_j)² else) and ∂η̄_ji/∂η_i
        x̄_i = Σ_j (q_ij − q_ji),  q_ij = ∂(λ_i · T_ij)/∂x_ij
            = F B_i + G x_ij (x_ij·B_i) + η̄_ij (s_i + s_j) G (λ_i·v_ij) x_ij

    with B_i = (A_i + A_j)ᵀ λ_i and G = (dF/dr)/r. Every sum runs over the row of i."""
    idx = nbrs.idx
    n = idx.shape[0]
    fn = jax.custom_vjp(forward)

    def fwd(*args):
        return forward(*args), args

    def bwd(res, lam):
        x, A, v, s, eta, is_wall = res
        pairs = pair_geometry(x, nbrs, model)
        F, x_ij = pairs.f, pairs.x_ij
        G = jnp.where(pairs.mask, quintic_dfdr_over_r(pairs.r, model.h, model.dim), 0.0)
        g = F[..., None] * x_ij
        lam_j = jnp.where((idx < n)[..., None], lam[idx], 0.0)
        A_sum = A[:, None] + A[idx]
        eta_i, eta_j, s_i, s_j = eta[:, None], eta[idx], s[:, None], s[idx]
        wall_i, wall_j = is_wall[:, None], is_wall[idx]
        harmonic = 2.0 * eta_i * eta_j / (eta_i + eta_j)
        eb_ij, eb_ji = jnp.where(wall_j, eta_i, harmonic), jnp.where(wall_i, eta_j, harmonic)
        c_ij, c_ji = eb_ij * (s_i + s_j) * F, eb_ji * (s_i + s_j) * F
        v_ij = v[:, None] - v[idx]
        li_v, lj_v = jnp.sum(lam[:, None] * v_ij, -1), jnp.sum(lam_j * v_ij, -1)
        A_bar = jnp.sum((lam[:, None] - lam_j)[..., :, None] * g[..., None, :], 1)
        v_bar = jnp.sum(c_ij, 1)[:, None] * lam - jnp.sum(c_ji[..., None] * lam_j, 1)
        s_bar = jnp.sum(F * (eb_ij * li_v - eb_ji * lj_v), 1)
        d_harmonic = 2.0 * eta_j**2 / (eta_i + eta_j) ** 2
        eta_bar = jnp.sum((s_i + s_j) * F * (jnp.where(wall_j, 1.0, d_harmonic) * li_v
                                             - jnp.where(wall_i, 0.0, d_harmonic) * lj_v), 1)
        B_i = jnp.sum(A_sum * lam[:, None, :, None], 2)
        B_j = jnp.sum(A_sum * lam_j[..., :, None], 2)
        q_ij = F[..., None] * B_i + (G * jnp.sum(x_ij * B_i, -1) + eb_ij * (s_i + s_j) * G * li_v)[..., None] * x_ij
        q_ji = F[..., None] * B_j + (G * jnp.sum(x_ij * B_j, -1) + eb_ji * (s_i + s_j) * G * lj_v)[..., None] * x_ij
        return jnp.sum(q_ij - q_ji, 1), A_bar, v_bar, s_bar, eta_bar, None

    fn.defvjp(fwd, bwd)
    return fn


def start(dtype):
    """The default sessile drop in ``dtype``, its initial state and a list with room to spare."""
    scene = sphjax.scenes.sessile_drop(dtype=dtype)
    return (scene, *prepare(scene, extra_capacity=8))


def one_step(scene, nbrs):
    """``f(state, params) -> state``: one Verlet step of ``scene`` with the list ``nbrs``."""
    step = rollout.make_step(scene.model)
    return lambda state, params: step(state, nbrs, scene.particles, params)[0]


def main():
    sc, st0, nb = start("float64")
    n = sc.particles.n
    keys = jax.random.split(jax.random.PRNGKey(0), 5)
    dx2 = sc.model.dx**2
    args = (st0.position, jax.random.normal(keys[0], (n, 2, 2)), jax.random.normal(keys[1], (n, 2)),
            dx2**2 * (1.0 + jax.random.uniform(keys[2], (n,))), 0.1 * (1.0 + jax.random.uniform(keys[3], (n,))))
    lam = jax.random.normal(keys[4], (n, 2))
    is_wall = sc.particles.is_wall
    forward = momentum_pass(sc.model, nb)
    by_hand = momentum_vjp(sc.model, nb, forward)

    def vjp_of(fn):
        return jax.jit(lambda *a: jax.vjp(lambda *b: fn(*b, is_wall), *a)[1](lam))

    auto, hand = vjp_of(forward)(*args), vjp_of(by_hand)(*args)
    agreement = {name: float(jnp.max(jnp.abs(a - b)) / jnp.max(jnp.abs(a)))
                 for name, a, b in zip(("x", "A", "v", "s", "eta"), auto, hand)}
    print("hand-written vs autodiff VJP, max relative difference:", agreement, flush=True)

    apply = jax.jit(lambda pullback, cotangent: pullback(cotangent))  # the backward pass alone

    def pullback_of(fn, *a):
        return jax.vjp(fn, *a)[1]

    fns = {"pass value": (jax.jit(lambda *a: forward(*a, is_wall)), args),
           "pass vjp autodiff": (vjp_of(forward), args), "pass vjp by hand": (vjp_of(by_hand), args),
           "pass backward autodiff": (apply, (pullback_of(lambda *b: forward(*b, is_wall), *args), lam)),
           "pass backward by hand": (apply, (pullback_of(lambda *b: by_hand(*b, is_wall), *args), lam))}
    for dtype in ("float64", "float32"):
        sc_d, st_d, nb_d = start(dtype)
        one = one_step(sc_d, nb_d)
        ct = jax.tree.map(jnp.ones_like, st_d)
        fns[f"step value {dtype}"] = (jax.jit(one), (st_d, sc_d.params))
        fns[f"step vjp {dtype}"] = (jax.jit(lambda s, p, c, one=one: jax.vjp(one, s, p)[1](c)), (st_d, sc_d.params, ct))
        fns[f"step backward {dtype}"] = (apply, (pullback_of(one, st_d, sc_d.params), ct))
    times = timer({k: f for k, (f, _) in fns.items()}, {k: a for k, (_, a) in fns.items()}, repeats=20)
    ms = {k: t["wall_ms"] for k, t in times.items()}
    ratios = {"pass: autodiff vjp / value": ms["pass vjp autodiff"] / ms["pass value"],
              "pass: hand vjp / value": ms["pass vjp by hand"] / ms["pass value"],
              "pass: autodiff / hand": ms["pass vjp autodiff"] / ms["pass vjp by hand"],
              "pass: autodiff backward / value": ms["pass backward autodiff"] / ms["pass value"],
              "pass: hand backward / value": ms["pass backward by hand"] / ms["pass value"],
              "step: backward float64 / value float64": ms["step backward float64"] / ms["step value float64"],
              "step: backward float32 / value float64": ms["step backward float32"] / ms["step value float64"],
              "step: vjp float64 / value float64": ms["step vjp float64"] / ms["step value float64"],
              "step: vjp float32 / value float64": ms["step vjp float32"] / ms["step value float64"]}
    for k, v in ms.items():
        print(f"{k:26s} {v:7.2f} ms")
    for k, v in ratios.items():
        print(f"{k:40s} {v:5.2f}")
    carry = {"state_bytes": sum(a.nbytes for a in jax.tree.leaves(st0)),
             "list_bytes": int(nb.idx.nbytes + nb.reference_position.nbytes)}
    carry["all_carries_of_1e4_steps_gb"] = 1e4 * (carry["state_bytes"] + carry["list_bytes"]) / 1e9
    print("one step's carry:", carry)
    write_results(RESULTS / "adjoint_cost.json",
                  {"machine": machine_info(), "scene": {"name": "sessile_drop()", "n": n, "pair_slots": list(nb.idx.shape)},
                   "best_ms_of_20": ms, "ratios": ratios, "carry": carry, "hand_vs_autodiff": agreement})


if __name__ == "__main__":
    main()
