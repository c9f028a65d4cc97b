"""The figures of `gradient_study.py`: the raw derivative against finite differences, the window
method's derivative, and the equilibrium angles of a σ batch against Young's law."""
from __future__ import annotations

import numpy as np


def plot_raw(data: dict, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.asarray(data["t"])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].semilogy(t, np.abs(data["d_sigma_1w"]), label="|dθ/dσ¹ʷ| forward mode (raw)")
    for eps, fd in data["fd_sigma_1w"].items():
        ax[0].semilogy(t, np.abs(fd), "--", label=f"|central FD|, step {eps}")
    ax[0].axhline(data["young_deg_per_sigma"], color="k", lw=0.8, label="Young")
    ax[0].set_xlabel("rollout length t"); ax[0].set_ylabel("degrees per unit σ"); ax[0].legend(fontsize=7)
    ax[0].set_title("raw derivative of θ(t) through the whole run")
    ax[1].plot(t, data["angle"]); ax[1].set_xlabel("t"); ax[1].set_ylabel("contact angle (deg)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_window(data: dict, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    runs = data["runs"]
    fig, axes = plt.subplots(1, len(runs), figsize=(5.5 * len(runs), 4), squeeze=False)
    for ax, (damping, run) in zip(axes[0], runs.items()):
        t = np.asarray(run["t"])
        ax.plot(t, run["d_sigma_1w"], label="dθ/dσ¹ʷ (forward, window)")
        ax.plot(t, -np.asarray(run["d_sigma_2w"]), ":", label="−dθ/dσ²ʷ")
        for eps, fd in run["fd_sigma_1w"].items():
            ax.plot(t, fd, "--", label=f"central FD, step {eps}")
        ax.axhline(data["young_deg_per_sigma"], color="k", lw=0.8, label="Young")
        ax.set_xlabel("time in the window"); ax.set_ylabel("degrees per unit σ")
        ax.set_title(f"damping {damping}"); ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def plot_equilibrium(data: dict, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = np.asarray(data["t"])
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for m in data["members"]:
        ax[0].plot(t, m["angle"], label=f"{m['sigma_1w']:.2f}, {m['sigma_2w']:.2f}")
    ax[0].set_xlabel("time in the window"); ax[0].set_ylabel("contact angle (deg)")
    ax[0].legend(title="σ¹ʷ, σ²ʷ", fontsize=7, ncol=2)
    s2 = data["scene"]["sigma_2w"]
    late = t > 0.75 * t[-1]
    pts = [(m["sigma_1w"], float(np.mean(np.asarray(m["angle"])[late]))) for m in data["members"] if m["sigma_2w"] == s2]
    x, y = np.array(sorted(pts)).T
    ax[1].plot(x, y, "o-", label="simulated (last quarter of the window)")
    xs = np.linspace(x.min(), x.max(), 50)
    ax[1].plot(xs, np.degrees(np.arccos(np.clip(s2 - xs, -1, 1))), "k", lw=0.8, label="Young")
    ax[1].set_xlabel("σ¹ʷ"); ax[1].set_ylabel("equilibrium angle (deg)"); ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
