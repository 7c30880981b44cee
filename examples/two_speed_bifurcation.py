r"""Two-speed helicopter transmission in high gear: bifurcation diagram of the ring's torsional
vibration over the dimensionless mesh frequency ω_h = 2π f_mesh/ω_n.

The system of "Research on nonlinear dynamic characteristics of high-speed gear in two-speed
transmission system" (double-planet set sun → p1 → p2 → ring, carrier → slipping friction
clutch → output shaft; ``gearjax/presets/two-speed-heli.toml``, built by
:func:`gearjax.two_speed.two_speed`). The paper's bifurcation diagram (ω_h = 0.3 … 2.5, 600 mesh
periods per value) reports jumps near ω_h ≈ 0.65 and 0.87, period-1 on 0.65–0.87, chaos on
1.04–1.25 and 1.41–1.87, period-2 on 1.27–1.40, period-2 → period-1 over 1.88–1.98 and period-1
above 2.0. This script computes the same diagram with gearjax and reports the intervals it finds.

What ω_h changes, and how it is swept
=====================================
ω_h sets the clutch slip σ = ω_h ω_n / Z_r and through it the nominal speeds and the mesh
frequency f_m = Z_r σ/2π = ω_h ω_n/2π. Comparing the leaves of two assembled models
(``two_speed(p, omega_h=a)`` and ``(…, omega_h=b)``) shows exactly three that differ: the mesh
frequency of every mesh (``m.meshes.frequency``), and the clutch's nominal slip and stick–slip
regularisation speed (``m.elements[0].nominal_slip``, ``m.elements[0].slip_scale`` = ratio × σ);
the clutch clamp force, the loads, the phases and every matrix are independent of ω_h (for either
``load_from``; the nominal body speeds enter no leaf since the model is not gyroscopic). With a
transmission error (``--te-amplitude-um`` > 0; 0 in the preset) its frequency ``te_freq`` = f_m is
a fourth such leaf. So the sweep is :func:`gearjax.sweep.sweep` over those leaves together
(``where`` returning a tuple, values (S, 3) or (S, 4)); :func:`check_swept_leaves` re-checks, at
start-up, that a model rebuilt at the sweep's largest ω_h equals the swept model leaf for leaf (a
guard against the builder changing).

Fixed-step RK4: the stable step scales with the mesh period (∝ 1/ω_h), so the steps per mesh
period (ρ h ≤ ``--stability``, default 0.1 as in ``examples/two_speed.py``) range over a decade.
The values are grouped into bands of step counts within a factor ``--band`` (1.25) and each band
runs as one :func:`sweep` with the band's largest count (one compilation per band).

Start (``--start``): ``equilibrium`` (default) — every value starts from the same quasi-static
equilibrium (of the model with the clutch as its constant sliding torque, as in
``examples/two_speed.py``; it does not depend on ω_h) with zero vibratory velocity; ``paper`` —
the paper's start: zero displacements (every mesh at the centre of its gap, unloaded) and the
dimensionless velocity ``--start-velocity`` (0.01) on every mesh, V q̇0 = 0.01 b ω_n (the
minimum-norm q̇0, made M-orthogonal to the free modes so that the set does not drift).
Integrated for ``--periods`` mesh periods, the last ``--window`` are the Poincaré samples (once
per mesh period). No continuation (each value starts afresh), so coexisting branches show only
where this start falls into them.

Assumed values (not given by the paper; the preset's values unless overridden):
``--te-amplitude-um`` ê (static transmission error ê sin 2π p_j on every mesh, preset 0),
``--half-backlash-um`` b (preset 50), ``--mesh-damping-scale`` (a factor on Table 1's mesh
damping, ζ ≈ 0.09 with the assumed 3 mm module), ``--load-from``: ``sun_force`` (preset; Table 1's
F_s sets every torque and the clamp force follows, so μ_d changes nothing) or ``clutch`` (Table
1's clamp force F_cl = 5936 N and μ_d set the clutch torque and with it every load: 674 N m of sun
torque at μ_d = 0.14 against 2813 N m from F_s). Scaling: the model is piecewise linear and
homogeneous in (loads, ê, b) — multiplying all three by α multiplies every displacement by α (the
clutch's friction is flat at the nominal slip) — so with ê = 0 and the equilibrium start the
teeth separate or not independently of the load level and of b, and b matters only once they
separate; the μ_d family
with ``--load-from clutch`` is therefore a family of (ê, b) relative to the load.

Outputs (``--out DIR``, file stem ``--name``, default ``two_speed_bifurcation``): ``NAME.png``
(for ``--main-mu``, default the first μ: ring torsional deviation u_r = r_b,r θ_r [µm] and the
ring–planet-2 mesh deflection δ/b (the paper's ring coordinate) Poincaré samples vs ω_h, motion
type and largest Lyapunov exponent per mesh period), with several μ also ``NAME_mu.png`` (one
panel of δ/b per μ with the motion type), ``NAME.json`` (inputs, gearjax version, per-value
results, intervals of each motion type, agreement with the paper's intervals per μ) and per μ a
checkpoint ``NAME_muX.json``/``.npz`` that ``--resume`` reuses (same inputs: only the figures are
redrawn). ``--figures DIR`` also copies the figures there with a compact ``NAME.json`` (inputs,
intervals, motion per value, λ₁ along the sweep; e.g. ``docs/figures``).

Motion type per value (Poincaré sequence x_k = (δ_k/b, δ̇_k/(b ω_n)) of the ring–p2 mesh of pair 1):
period-1 when every point lies within 10 ``--atol`` of the others (a residual transient of that
size would otherwise be read as period-n by a test relative to the spread); period-n by
:func:`gearjax.nonlinear.period_n` (tolerance `rtol` × spread + ``--atol``); else
"settling" when every n-th subsequence still contracts steadily over the window (transient longer
than the run); else, where a Lyapunov exponent was computed, :func:`gearjax.nonlinear.classify_motion`;
otherwise the 0–1 test (:func:`gearjax.nonlinear.zero_one_test`; K < 0.2 quasi-periodic, K > 0.7
chaotic, else undecided).

Lyapunov exponent: :func:`gearjax.nonlinear.largest_lyapunov_exponent` on every ``--lyap-every``-th
value (0: none), same step as the sweep, over ``--lyap-periods`` (default 300) periods from the
same start with the tangent vector carried from t = 0; λ₁ is the mean log growth per period over
the last half of those periods (leaving out the tangent vector's initial alignment, which
otherwise biases a short estimate by ~ ln(projection)/(window T)). Classification uses
λ₁ against the tolerance 0.5/(window T). The model has three neutral free modes (K u = 0): the
double-planet set's two kinematic freedoms (a planetary set is a two-degree-of-freedom
differential; the ring carries only its constant output torque, with c1 following the carrier)
and — since the slipping clutch's torque does not depend on the slip (flat dynamic-friction law) —
the clutch's output side c2 with the output shaft; their velocity–angle Jordan blocks make a naive
estimate decay only like ln t / t towards 0⁺ for any motion. The tangent vector is started
M-orthogonal to every free mode in position and velocity, which the linearised dynamics leave
(nearly: up to the friction law's small slope) invariant, since the internal and constant loads
conserve their momenta.

Run: ``python examples/two_speed_bifurcation.py --out out/two_speed_bifurcation`` (60 values ×
300 periods, about 2 min on 2 CPU cores); the paper's setting: ``--n-values 400 --periods 600
--window 100``; ``--mu 0.17 0.16 … 0.11`` repeats the sweep for several clutch dynamic friction
coefficients (with ``--load-from clutch``, else μ_d has no effect). The README's section "Two-speed
transmission: bifurcation diagrams" gives the commands of its figures and the results.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import gearjax
from gearjax import nonlinear, solve, static
from gearjax.dynamics import make_system
from gearjax.sweep import sweep
from gearjax.two_speed import PAPER, load_two_speed_preset, two_speed

#: The paper's motion-type intervals (read from its text; ω_h).
PAPER_INTERVALS = [
    {"from": 0.30, "to": 0.65, "type": "not stated; a jump near 0.65"},
    {"from": 0.65, "to": 0.87, "type": "period-1"},  # with a jump near 0.87 at its end
    {"from": 1.04, "to": 1.25, "type": "chaotic"},
    {"from": 1.27, "to": 1.40, "type": "period-2"},
    {"from": 1.41, "to": 1.87, "type": "chaotic"},
    {"from": 1.88, "to": 1.98, "type": "period-2 → period-1"},
    {"from": 2.00, "to": 2.50, "type": "period-1"},
]

WHERE = lambda m: (m.meshes.frequency, m.elements[0].nominal_slip, m.elements[0].slip_scale)
#: With a transmission error its frequency (= f_m) is a fourth ω_h-dependent leaf.
WHERE_TE = lambda m: (m.meshes.frequency, m.meshes.te_freq, m.elements[0].nominal_slip,
                      m.elements[0].slip_scale)


def where_for(params):
    """The ω_h-dependent leaves of the model `params` builds (with ``te_freq`` when ê ≠ 0)."""
    return WHERE if float(np.asarray(params.te_amplitude)) == 0.0 else WHERE_TE


def leaf_values(model, where=WHERE) -> np.ndarray:
    """The ω_h-dependent leaves of `model` as one row (each leaf is uniform)."""
    out = []
    for leaf in where(model):
        a = np.asarray(leaf).ravel()
        if not np.allclose(a, a[0], rtol=1e-13, atol=0):
            raise ValueError("an ω_h-dependent leaf is not uniform; this sweep assumes it is")
        out.append(a[0])
    return np.array(out)


def check_swept_leaves(base, params, wh: float, mu: float, where=WHERE) -> None:
    """A model rebuilt at `wh` must equal `base` with the swept leaves replaced."""
    import equinox as eqx

    ref, _ = two_speed(params, omega_h=wh)
    v = leaf_values(ref, where)
    new = eqx.tree_at(where, base, tuple(jnp.broadcast_to(c, jnp.shape(lf)) for c, lf in zip(v, where(base))))
    for a, b in zip(jax.tree_util.tree_leaves(new), jax.tree_util.tree_leaves(ref)):
        if np.shape(a) != np.shape(b) or not np.allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=0):
            raise RuntimeError(f"two_speed(omega_h={wh}, mu_d={mu}) differs from the swept model in a leaf "
                               "other than the swept ones: build one model per ω_h instead.")


# --------------------------------------------------------------------------------------------
# classification
# --------------------------------------------------------------------------------------------
def classify(x: np.ndarray, lam: float | None, *, rtol: float, atol: float, lyap_tol: float) -> dict:
    if nonlinear.spread_within_atol(x, atol):  # every point within 10 atol: period-1 at this resolution
        return {"type": "period-1", "n": 1, "note": "spread < 10 atol"}
    atol_v = jnp.full(x.shape[1], atol)
    n = int(nonlinear.period_n(x, rtol, atol=atol_v))
    if n > 0:
        return {"type": f"period-{n}", "n": n}
    ns = nonlinear.settling_period(x)
    if ns:
        return {"type": f"settling → period-{ns}", "n": ns}
    if lam is not None and math.isfinite(lam):
        m = nonlinear.classify_motion(x, lam, lyap_tol=lyap_tol, rtol=rtol)
        return {"type": m.label, "n": m.n, "zero_one_K": m.k01}
    k = float(nonlinear.zero_one_test(x[:, 0]))
    kind = "quasi-periodic" if k < 0.2 else "chaotic" if k > 0.7 else "non-periodic (0–1 undecided)"
    return {"type": kind, "n": 0, "zero_one_K": k}


def coarse_type(t: str) -> str:
    """period-1 | period-2 | period-n | non-periodic (chaotic, quasi-periodic, undecided) | other;
    a run still settling counts as the period it settles to."""
    t = t.replace("settling → ", "").replace("settling→", "")
    if t in ("period-1", "period-2"):
        return t
    if t.startswith("period-"):
        return "period-n"
    if t in ("chaotic", "quasi-periodic") or t.startswith("non-periodic"):
        return "non-periodic"
    return "other"


#: The paper's intervals that name one motion type, as (from, to, coarse type).
PAPER_CHECK = [(0.65, 0.87, "period-1"), (1.04, 1.25, "non-periodic"), (1.27, 1.40, "period-2"),
               (1.41, 1.87, "non-periodic"), (2.00, 2.50, "period-1")]


def paper_agreement(wh: np.ndarray, types: list[str]) -> list[dict]:
    """Per interval of the paper: how many of our values inside it have the paper's motion type
    (coarse: a settling run counts as its period; for the paper's chaos any non-periodic motion
    counts, and `chaotic` counts only our "chaotic")."""
    out = []
    for lo, hi, kind in PAPER_CHECK:
        sel = [t for w, t in zip(wh, types) if lo <= w <= hi]
        ours = [coarse_type(t) for t in sel]
        row = {"from": lo, "to": hi, "paper": kind, "n_values": len(sel),
               "agree": int(sum(o == kind for o in ours))}
        if kind == "non-periodic":
            row["chaotic"] = int(sum(t == "chaotic" for t in sel))
        row["ours"] = {k: ours.count(k) for k in sorted(set(ours))}
        out.append(row)
    return out


def coarse_intervals(wh: np.ndarray, types: list[str], min_run: int = 3) -> list[dict]:
    """:func:`intervals` of :func:`coarse_type` along ω_h; a run of fewer than `min_run` values
    between two runs of one type (each at least `min_run` long) is absorbed into them (counted in
    ``absorbed``), so isolated values do not split an interval."""
    runs = [{**iv, "absorbed": 0} for iv in intervals(wh, [coarse_type(t) for t in types])]
    k = 1
    while k < len(runs) - 1:
        a, m, b = runs[k - 1:k + 2]
        if m["n_values"] < min_run and a["type"] == b["type"] and min(a["n_values"], b["n_values"]) >= min_run:
            runs[k - 1:k + 2] = [{"from": a["from"], "to": b["to"], "type": a["type"],
                                  "n_values": a["n_values"] + m["n_values"] + b["n_values"],
                                  "absorbed": a["absorbed"] + b["absorbed"] + m["n_values"]}]
            k = 1  # the merged run may now neighbour another short one: scan again
        else:
            k += 1
    return runs


def intervals(wh: np.ndarray, types: list[str]) -> list[dict]:
    """Maximal runs of equal motion type along the sorted ω_h grid."""
    out = []
    i = 0
    while i < len(wh):
        j = i
        while j + 1 < len(wh) and types[j + 1] == types[i]:
            j += 1
        out.append({"from": float(wh[i]), "to": float(wh[j]), "type": types[i], "n_values": j - i + 1})
        i = j + 1
    return out


# --------------------------------------------------------------------------------------------
# Lyapunov exponent with the rigid mode projected out
# --------------------------------------------------------------------------------------------
def m_orthogonal_to_free_modes(model, v: np.ndarray) -> np.ndarray:
    """Rows of `v` (…, n) with their components along the free modes (K̄ u = 0,
    :func:`gearjax.static.rigid_body_modes`; three with a slipping clutch) removed M-orthogonally."""
    M = np.asarray(model.mass)
    U = np.asarray(static.rigid_body_modes(model))
    return v - (v @ M @ U) @ np.linalg.solve(U.T @ M @ U, U.T)


def rigid_free_tangent(model, system, seed: int = 0) -> jnp.ndarray:
    rng = np.random.default_rng(seed)
    v = m_orthogonal_to_free_modes(model, rng.standard_normal((2, model.n_dofs)))
    s = np.asarray(system.scales.q_scale)
    wref = float(system.scales.omega_ref)
    vs = np.concatenate([v[0] / s, v[1] / (s * wref)])
    return jnp.asarray(vs / np.linalg.norm(vs))


def lyapunov(model, y0, h, sp, periods, window, omega_ref, length):
    """λ₁ [1/s]: the tangent vector runs from t = 0 (renormalised every period) and λ₁ is the mean
    log growth of the last `window` periods, so the initial alignment of the tangent vector (a
    bias ~ ln(projection)/(window T)) is left out."""
    system = make_system(model, omega_ref=omega_ref, length_scale=length)
    v0 = rigid_free_tangent(model, system)
    _, logs, _ = nonlinear.largest_lyapunov_exponent(system, y0, h=h, steps_per_period=sp, n_periods=periods,
                                                     v0=v0, return_history=True)
    return float(np.mean(np.asarray(logs)[-window:]) / (h * sp))


# --------------------------------------------------------------------------------------------
# one μ
# --------------------------------------------------------------------------------------------
def initial_state(base, tmodel, p, info, args):
    """(q0, q̇0): the quasi-static equilibrium at rest (``--start equilibrium``), or the paper's
    start (``--start paper``): zero displacements (every mesh at the centre of its gap) and the
    dimensionless relative velocity ``--start-velocity`` (0.01) on every mesh, i.e. V q̇0 =
    0.01 b ω_n (minimum-norm q̇0, made M-orthogonal to the free modes so the set does not drift)."""
    n = base.n_dofs
    if args.start == "equilibrium":
        return np.asarray(static.static_equilibrium(tmodel, ts=jnp.zeros(1)).q[0]), np.zeros(n)
    b, wn = float(p.backlash), float(info.omega_n)
    V = np.asarray(base.mesh_rows)
    qd = np.linalg.pinv(V) @ np.full(V.shape[0], args.start_velocity * b * wn)
    return np.zeros(n), m_orthogonal_to_free_modes(base, qd)


def run_mu(params, mu: float, wh: np.ndarray, args) -> dict:
    p = params.replace(mu_dynamic=mu)
    where = where_for(p)
    base, info = two_speed(p, omega_h=float(wh[0]))
    check_swept_leaves(base, p, float(wh[-1]), mu, where)
    tmodel, _ = two_speed(p, omega_h=float(wh[0]), clutch="torque")
    q0, qd0 = initial_state(base, tmodel, p, info, args)
    b, wn = float(p.backlash), float(info.omega_n)
    rows = np.stack([leaf_values(two_speed(p, omega_h=float(w))[0], where) for w in wh])
    f_m = rows[:, 0]
    # steps per period per value, then bands within a factor args.band (one compile per band)
    npp = args.n_per_period
    spp = np.array([solve.fixed_step_count(eqx_replace(base, r, where), stability=args.stability, n_per_period=npp)
                    for r in rows])
    bands, start = [], 0
    order = np.argsort(-spp)  # coarsest ω_h (most steps) first
    while start < len(order):
        top = spp[order[start]]
        end = start
        while end + 1 < len(order) and spp[order[end + 1]] * args.band >= top:
            end += 1
        bands.append((int(top), order[start:end + 1]))
        start = end + 1
    ring = base.dof_labels.index("ring.u")
    jm = base.mesh_labels.index("ring-p2_1")
    U = np.empty((len(wh), args.window))
    X = np.empty((len(wh), args.window, 2))
    dmin = np.empty(len(wh))
    sep = np.empty(len(wh))
    back = np.empty(len(wh), dtype=bool)
    status = np.empty(len(wh), dtype=int)
    steps_used = np.empty(len(wh), dtype=int)
    t0 = time.perf_counter()
    for s, idx in bands:
        res = sweep(base, where, rows[idx], method="fixed", steps_per_period=int(s), n_periods=args.window,
                    n_transient=args.periods - args.window, saveat="dense", n_per_period=npp,
                    y0=(q0, qd0), omega_ref=wn, length_scale=b, chunk_size=args.chunk, progress=False)
        d = np.asarray(res.mesh_deflection)  # (S, T, m)
        qd = np.asarray(res.qdot)
        rowsj = np.asarray(base.mesh_rows[jm])
        X[idx, :, 0] = d[:, ::npp, jm] / b
        X[idx, :, 1] = (qd[:, ::npp] @ rowsj) / (b * wn)
        U[idx] = np.asarray(res.q)[:, ::npp, ring]
        dmin[idx] = d.min(axis=(1, 2)) / b
        sep[idx] = (d < b).any(axis=2).mean(axis=1)
        back[idx] = (d < -b).any(axis=(1, 2))
        status[idx] = np.asarray(res.status)
        steps_used[idx] = s
        print(f"  μ_d = {mu}: band of {len(idx)} values at {s} steps/period done "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)
    t_sweep = time.perf_counter() - t0
    # Lyapunov exponent on a subset
    lam = np.full(len(wh), np.nan)
    t1 = time.perf_counter()
    lp = min(args.periods, args.lyap_periods)
    if args.lyap_every > 0:
        y0 = jnp.concatenate([jnp.asarray(q0), jnp.asarray(qd0)])
        for i in range(0, len(wh), args.lyap_every):
            mi = eqx_replace(base, rows[i], where)
            lam[i] = lyapunov(mi, y0, 1.0 / (f_m[i] * steps_used[i]), int(steps_used[i]), lp,
                              lp // 2, wn, b)
        print(f"  μ_d = {mu}: λ₁ at {int(np.sum(~np.isnan(lam)))} values done "
              f"({time.perf_counter() - t1:.1f} s)", flush=True)
    t_lyap = time.perf_counter() - t1
    # classification (λ₁ tolerance: half of 1/(window T), about the estimate's resolution)
    results, types = [], []
    for i in range(len(wh)):
        tol = 0.5 * f_m[i] / args.window
        li = None if math.isnan(lam[i]) else float(lam[i])
        c = classify(X[i], li, rtol=args.rtol, atol=args.atol, lyap_tol=tol)
        types.append(c["type"].replace("settling → ", "settling→"))
        results.append({
            "omega_h": float(wh[i]), "mesh_frequency_Hz": float(f_m[i]), "steps_per_period": int(steps_used[i]),
            "status": int(status[i]), "motion": c, "lyapunov_1_per_s": li,
            "lyapunov_per_mesh_period": None if li is None else li / f_m[i],
            "n_distinct_poincare_points": int(_n_distinct(X[i], args.atol)),
            "min_deflection_over_half_backlash_all_meshes": float(dmin[i]),
            "teeth_separate": bool(dmin[i] < 1.0),
            "separated_fraction_of_samples": float(sep[i]),
            "back_flank_contact": bool(back[i]),
            "ring_u_um": {"min": float(1e6 * U[i].min()), "max": float(1e6 * U[i].max())},
        })
    return {"mu_dynamic": mu, "clutch_normal_force_N": float(info.clutch_normal_force),
            "clutch_torque_N_m": float(info.clutch_torque), "sun_torque_N_m": float(info.torques["sun"]),
            "results": results, "intervals": intervals(wh, types),
            "paper_agreement": paper_agreement(wh, types), "wall_sweep_s": t_sweep,
            "wall_lyapunov_s": t_lyap, "bands": [[s, len(i)] for s, i in bands],
            "_U": U, "_X": X, "_lam": lam}


def _n_distinct(x, tol):
    c = []
    for p in x:
        if not any(np.max(np.abs(p - q)) < tol for q in c):
            c.append(p)
            if len(c) > 50:
                break
    return len(c)


def eqx_replace(model, row, where=WHERE):
    import equinox as eqx

    return eqx.tree_at(where, model, tuple(jnp.broadcast_to(jnp.asarray(c), jnp.shape(lf)).astype(lf.dtype)
                                           for c, lf in zip(row, where(model))))


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------
_COLOURS = {"period-1": "C0", "period-2": "C1", "quasi-periodic": "C2", "chaotic": "C3"}


def _colour(t: str) -> str:
    if t in _COLOURS:
        return _COLOURS[t]
    if t.startswith("settling") and t.endswith("period-1"):
        return "#9ecae1"  # light blue: settling towards period-1
    if t.startswith("settling") and t.endswith("period-2"):
        return "#fdd0a2"
    if t.startswith("period-"):
        return "C5"  # period-n, n > 2
    return "0.6"


def _legend_types(ax, **kw):
    for t, c in list(_COLOURS.items()) + [("period-n > 2", "C5"), ("settling → period-1", "#9ecae1"),
                                          ("settling → period-2", "#fdd0a2"), ("undecided", "0.6")]:
        ax.scatter([], [], c=c, marker="s", s=14, label=t)
    ax.legend(fontsize=6.5, ncol=8, loc="lower left", frameon=False, borderaxespad=0.1, handletextpad=0.2,
              columnspacing=1.0, **kw)


def _assumed_text(run_inputs: dict) -> str:
    a = run_inputs
    start = ("zero displacements, mesh velocities 0.01 b ω_n (the paper's start)" if a["start"] == "paper"
             else "quasi-static equilibrium")
    return (f"assumed: transmission error ê = {a['te_amplitude_um']:g} µm, half backlash b = "
            f"{a['half_backlash_um']:g} µm, loads from {a['load_from']}, start: {start}")


def _paper_shading(ax):
    for iv in PAPER_INTERVALS[1:]:
        ax.axvspan(iv["from"], iv["to"], color=_colour(iv["type"]), alpha=0.10, lw=0)


def figure(wh, run, inputs: dict, path: Path, dpi: int = 100) -> Path:
    """Main diagram of one μ: ring torsional deviation and ring–p2 mesh deflection Poincaré
    samples vs ω_h, motion type per value and λ₁ (per mesh period) along the sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a0, a1, a2) = plt.subplots(3, 1, figsize=(10, 8.4), sharex=True,
                                     gridspec_kw={"height_ratios": [3, 3, 1.6]})
    U, X = run["_U"], run["_X"]
    W = np.repeat(wh[:, None], U.shape[1], axis=1)
    a0.plot(W.ravel(), 1e6 * U.ravel(), ",", color="k", alpha=0.7)
    a0.set_ylabel("ring torsional deviation\nu_r = r_b,r θ_r [µm]\n(incl. static wind-up)", fontsize=8)
    lo, hi = np.percentile(1e6 * U, [0.5, 99.5])
    pad = 0.15 * (hi - lo) + 1e-3
    a0.set_ylim(lo - pad, hi + pad)
    out = (1e6 * U < lo - pad) | (1e6 * U > hi + pad)
    if out.any():
        wo = wh[out.any(axis=1)]
        a0.text(0.99, 0.03, f"{int(out.sum())} samples at ω_h = {wo.min():.3f}–{wo.max():.3f} outside the range "
                f"(u_r from {1e6 * U.min():.0f} to {1e6 * U.max():.0f} µm)", transform=a0.transAxes,
                ha="right", fontsize=7, bbox={"fc": "w", "ec": "none", "alpha": 0.8})
    a1.plot(W.ravel(), X[:, :, 0].ravel(), ",", color="k", alpha=0.7)
    a1.axhline(1.0, color="C3", ls="--", lw=0.8, label="δ = b: tooth separation below")
    a1.set_ylabel("ring–planet-2 mesh\ndeflection δ/b [-]", fontsize=8)
    a1.legend(fontsize=7, loc="upper right")
    _paper_shading(a1)
    types = [r["motion"]["type"] for r in run["results"]]
    a2.scatter(wh, np.zeros_like(wh), c=[_colour(t) for t in types], marker="|", s=120)
    a2.set_ylim(-0.5, 1.2)
    a2.set_yticks([])
    a2.set_ylabel("motion", fontsize=8)
    _legend_types(a2, bbox_to_anchor=(0.0, 1.0))
    lam = run["_lam"]
    ok = ~np.isnan(lam)
    if ok.any():
        f_m = np.array([r["mesh_frequency_Hz"] for r in run["results"]])
        ax2 = a2.twinx()
        ax2.plot(wh[ok], lam[ok] / f_m[ok], "o-", ms=2.5, lw=0.7, color="C4")
        ax2.axhline(0, color="C4", lw=0.5, ls=":")
        ax2.set_ylabel("λ₁ per mesh\nperiod [-]", color="C4", fontsize=8)
    for a in (a0, a1, a2):
        a.grid(alpha=0.3)
    a2.set_xlabel("dimensionless mesh frequency ω_h = 2π f_mesh / ω_n [-]")
    fig.suptitle(f"Bifurcation of the ring's torsional vibration vs ω_h, μ_d = {run['mu_dynamic']:g} "
                 f"({len(wh)} values, {inputs['periods']} mesh periods, last {inputs['window_periods']} "
                 f"as Poincaré samples)\ngearjax model of \"{PAPER}\", Fig. 3\n{_assumed_text(inputs)}\n"
                 "shading: the paper's intervals (blue period-1, orange period-2, red chaos)", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def family_figure(wh, runs, inputs: dict, path: Path, dpi: int = 90) -> Path:
    """One panel per μ: ring–p2 mesh deflection Poincaré samples (the paper's ring coordinate)
    with the motion type per value as a strip underneath."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nr = len(runs)
    fig, axes = plt.subplots(2 * nr, 1, figsize=(10, 1.75 * nr + 1.4), sharex=True,
                             gridspec_kw={"height_ratios": [4, 0.55] * nr, "hspace": 0.08})
    allX = np.concatenate([r["_X"][:, :, 0].ravel() for r in runs])
    lo, hi = np.percentile(allX, [0.2, 99.8])
    lo = min(lo, 0.9)
    pad = 0.08 * (hi - lo)
    for k, run in enumerate(runs):
        a, s = axes[2 * k], axes[2 * k + 1]
        X = run["_X"]
        W = np.repeat(wh[:, None], X.shape[1], axis=1)
        a.plot(W.ravel(), X[:, :, 0].ravel(), ",", color="k", alpha=0.7)
        a.axhline(1.0, color="C3", ls="--", lw=0.6)
        a.set_ylim(lo - pad, hi + pad)
        a.text(0.005, 0.93, f"μ_d = {run['mu_dynamic']:g}", transform=a.transAxes, fontsize=8, va="top",
               bbox={"fc": "w", "ec": "none", "alpha": 0.8})
        a.set_ylabel("δ/b", fontsize=7)
        a.tick_params(labelsize=7)
        a.grid(alpha=0.3)
        types = [r["motion"]["type"] for r in run["results"]]
        s.scatter(wh, np.zeros_like(wh), c=[_colour(t) for t in types], marker="|", s=60)
        s.set_yticks([])
        s.set_ylim(-1, 1)
    _legend_types(axes[0], bbox_to_anchor=(0.0, 1.0))
    axes[-1].set_xlabel("dimensionless mesh frequency ω_h = 2π f_mesh / ω_n [-]")
    fig.suptitle("Clutch dynamic friction μ_d: ring–planet-2 mesh deflection δ/b, Poincaré samples vs ω_h, with the "
                 "motion type per value\n"
                 f"gearjax model of \"{PAPER}\" (Fig. 5)\n{_assumed_text(inputs)}", fontsize=8.5, y=0.995)
    fig.subplots_adjust(left=0.07, right=0.98, top=1 - 1.15 / (1.75 * nr + 1.4), bottom=0.5 / (1.75 * nr + 1.4))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _r(x, d: int = 4):
    return None if x is None else float(f"{x:.{d}g}")


def compact(summary: dict) -> dict:
    """The results without the per-value detail (a few kB per μ): inputs, coarse intervals and the
    agreement with the paper per μ, the motion type per value as one letter each (key in
    ``motion_codes``), λ₁ per mesh period along the sweep, where the teeth separate."""
    labels = sorted({x["motion"]["type"] for r in summary["runs"] for x in r["results"]})
    letters = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
    if len(labels) > len(letters):
        raise ValueError("too many motion labels for one-letter codes")
    code = dict(zip(labels, letters))
    runs = []
    for r in summary["runs"]:
        res = r["results"]
        runs.append({
            "mu_dynamic": r["mu_dynamic"], "clutch_torque_N_m": _r(r["clutch_torque_N_m"], 6),
            "sun_torque_N_m": _r(r["sun_torque_N_m"], 6),
            "coarse_intervals": [{**iv, "from": _r(iv["from"], 5), "to": _r(iv["to"], 5)}
                                 for iv in r["coarse_intervals"]],
            "paper_agreement": r["paper_agreement"],
            "motion_per_value": "".join(code[x["motion"]["type"]] for x in res),
            "lyapunov_per_mesh_period": [[_r(x["omega_h"], 5), _r(x["lyapunov_per_mesh_period"], 3)]
                                         for x in res if x["lyapunov_per_mesh_period"] is not None],
            "teeth_separate_per_value": "".join("1" if x["teeth_separate"] else "0" for x in res),
            "min_deflection_over_half_backlash": _r(min(x["min_deflection_over_half_backlash_all_meshes"]
                                                        for x in res)),
            "wall_sweep_s": _r(r["wall_sweep_s"], 3), "wall_lyapunov_s": _r(r["wall_lyapunov_s"], 3)})
    inp = {k: v for k, v in summary["inputs"].items() if k not in ("omega_h", "params_SI")}
    inp["omega_h"] = {"from": summary["inputs"]["omega_h"][0], "to": summary["inputs"]["omega_h"][-1],
                      "n": len(summary["inputs"]["omega_h"]), "spacing": "linspace"}
    return {"paper": summary["paper"], "gearjax_version": summary["gearjax_version"], "inputs": inp,
            "paper_intervals": summary["paper_intervals"], "motion_codes": {v: k for k, v in code.items()},
            "runs": runs, "command": summary["command"],
            "reused_checkpoints": summary["reused_checkpoints"], "wall_s": _r(summary["wall_s"], 3)}


def _signature(args) -> dict:
    keys = ("n_values", "wh_min", "wh_max", "periods", "window", "stability", "band", "n_per_period",
            "lyap_every", "lyap_periods", "te_amplitude_um", "half_backlash_um", "load_from", "start",
            "start_velocity", "mesh_damping_scale")
    return {k: getattr(args, k) for k in keys}


def main(argv=None) -> dict:
    import sys

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/two_speed_bifurcation"))
    ap.add_argument("--figures", type=Path, default=None,
                    help="also write the figure(s) and a compact results JSON here (e.g. docs/figures)")
    ap.add_argument("--name", default="two_speed_bifurcation", help="file name stem of the outputs")
    ap.add_argument("--n-values", type=int, default=60, help="ω_h values (paper: ≥ 400)")
    ap.add_argument("--wh-min", type=float, default=0.3)
    ap.add_argument("--wh-max", type=float, default=2.5)
    ap.add_argument("--periods", type=int, default=300, help="mesh periods per value (paper: 600)")
    ap.add_argument("--window", type=int, default=100, help="last periods kept as Poincaré samples")
    ap.add_argument("--mu", type=float, nargs="+", default=None,
                    help="clutch dynamic friction μ_d values (default: the preset's); paper 0.17 … 0.11")
    ap.add_argument("--main-mu", type=float, default=None, help="μ_d of the main figure (default: the first)")
    ap.add_argument("--te-amplitude-um", type=float, default=None,
                    help="transmission-error amplitude ê on every mesh [µm] (preset: 0; not given by the paper)")
    ap.add_argument("--half-backlash-um", type=float, default=None,
                    help="half backlash b on every mesh [µm] (preset: 50; not given by the paper)")
    ap.add_argument("--load-from", choices=("sun_force", "clutch"), default=None,
                    help="sun_force (preset): loads from Table 1's F_s, clamp force follows, μ_d has no effect; "
                         "clutch: Table 1's clamp force F_cl and μ_d set the clutch torque and every load")
    ap.add_argument("--mesh-damping-scale", type=float, default=1.0,
                    help="factor on Table 1's three mesh damping coefficients")
    ap.add_argument("--start", choices=("equilibrium", "paper"), default="equilibrium",
                    help="equilibrium: quasi-static equilibrium at rest; paper: zero displacements, "
                         "mesh velocities --start-velocity × b ω_n")
    ap.add_argument("--start-velocity", type=float, default=0.01, help="dimensionless start velocity (paper 0.01)")
    ap.add_argument("--stability", type=float, default=0.1, help="ρ·h bound of the fixed RK4 step")
    ap.add_argument("--band", type=float, default=1.25, help="step-count ratio within one compiled band")
    ap.add_argument("--n-per-period", type=int, default=4, help="dense samples per mesh period (contact check)")
    ap.add_argument("--lyap-every", type=int, default=6, help="λ₁ on every k-th value (0: none)")
    ap.add_argument("--lyap-periods", type=int, default=300,
                    help="periods of each λ₁ run (at most --periods; λ₁ from the last half)")
    ap.add_argument("--rtol", type=float, default=1e-3, help="period_n tolerance relative to the spread")
    ap.add_argument("--atol", type=float, default=1e-4, help="period_n absolute tolerance (units b, b ω_n)")
    ap.add_argument("--chunk", type=int, default=None, help="lanes per jit(vmap) call")
    ap.add_argument("--resume", action="store_true",
                    help="reuse the per-μ checkpoints in --out written by an earlier run with the same inputs")
    args = ap.parse_args(argv)
    if not 0 < args.window < args.periods:
        ap.error("need 0 < --window < --periods")
    t_start = time.perf_counter()
    params = load_two_speed_preset()
    changes = {}
    if args.te_amplitude_um is not None:
        changes["te_amplitude"] = 1e-6 * args.te_amplitude_um
    if args.half_backlash_um is not None:
        changes["backlash"] = 1e-6 * args.half_backlash_um
    if args.load_from is not None:
        changes["load_from"] = args.load_from
    if args.mesh_damping_scale != 1.0:
        for k in ("c_sun_p1", "c_p1_p2", "c_ring_p2"):
            changes[k] = args.mesh_damping_scale * float(getattr(params, k))
    params = params.replace(**changes)
    mus = args.mu if args.mu else [float(params.mu_dynamic)]
    wh = np.linspace(args.wh_min, args.wh_max, args.n_values)
    args.out.mkdir(parents=True, exist_ok=True)
    sig = _signature(args)
    runs = []
    for mu in mus:
        ckj, ckz = (args.out / f"{args.name}_mu{mu:g}.{e}" for e in ("json", "npz"))
        if args.resume and ckj.exists() and ckz.exists():
            r = json.loads(ckj.read_text())
            if r.pop("_signature", None) == sig:
                z = np.load(ckz)
                r.update(_U=z["U"], _X=z["X"], _lam=z["lam"], _reused=True)
                runs.append(r)
                print(f"μ_d = {mu}: reused {ckj} and {ckz}", flush=True)
                continue
        print(f"μ_d = {mu}: {args.n_values} values of ω_h in [{args.wh_min}, {args.wh_max}], "
              f"{args.periods} periods ({args.window} kept)", flush=True)
        r = run_mu(params, mu, wh, args)
        np.savez_compressed(ckz, U=r["_U"], X=r["_X"], lam=r["_lam"])
        ckj.write_text(json.dumps(
            {**{k: v for k, v in r.items() if not k.startswith("_")}, "_signature": sig}))
        runs.append(r)
    inputs = {
        "preset": "two-speed-heli",
        "params_SI": {k: (v if isinstance(v, (int, str)) else float(np.asarray(v)))
                      for k, v in dataclasses.asdict(params).items()},
        "te_amplitude_um": round(1e6 * float(np.asarray(params.te_amplitude)), 9),
        "half_backlash_um": round(1e6 * float(np.asarray(params.backlash)), 9),
        "load_from": params.load_from, "mesh_damping_scale": args.mesh_damping_scale,
        "omega_h": wh.tolist(), "mu_dynamic": mus, "periods": args.periods, "window_periods": args.window,
        "method": "fixed RK4 (gearjax.sweep.sweep over the mesh frequency, clutch nominal slip and "
                  "slip scale together, and the transmission-error frequency when ê ≠ 0)",
        "stability_rho_h": args.stability, "band": args.band,
        "n_per_period": args.n_per_period, "period_n_rtol": args.rtol, "period_n_atol": args.atol,
        "lyapunov_every": args.lyap_every, "lyapunov_periods": min(args.periods, args.lyap_periods),
        "start": args.start,
        "initial_state": ("quasi-static equilibrium (clutch as its sliding torque), zero vibratory velocity"
                          if args.start == "equilibrium" else
                          f"zero displacements, every mesh's relative velocity {args.start_velocity} b ω_n "
                          "(minimum-norm, M-orthogonal to the free modes)") + "; no continuation",
        "response": "ring torsional deviation u_r (dof ring.u) and ring–p2 mesh deflection of pair 1 / b",
    }
    for r in runs:  # recomputed here so that a --resume run uses the current rules
        types = [x["motion"]["type"] for x in r["results"]]
        r["paper_agreement"] = paper_agreement(wh, types)
        r["coarse_intervals"] = coarse_intervals(wh, types)
    imain = mus.index(args.main_mu) if args.main_mu in mus else 0
    fig = figure(wh, runs[imain], inputs, args.out / f"{args.name}.png")
    figs = [fig]
    if len(runs) > 1:
        figs.append(family_figure(wh, runs, inputs, args.out / f"{args.name}_mu.png"))
    summary = {
        "paper": PAPER,
        "gearjax_version": gearjax.__version__,
        "command": "python examples/two_speed_bifurcation.py " + " ".join(
            a for a in (sys.argv[1:] if argv is None else argv) if a != "--resume"),
        "reused_checkpoints": [r["mu_dynamic"] for r in runs if r.get("_reused")],
        "inputs": inputs,
        "paper_intervals": PAPER_INTERVALS,
        "runs": [{k: v for k, v in r.items() if not k.startswith("_")} for r in runs],
        "figures": [str(f) for f in figs],
        "wall_s": time.perf_counter() - t_start,
    }
    (args.out / f"{args.name}.json").write_text(json.dumps(summary, indent=2))
    if args.figures is not None:
        import shutil

        args.figures.mkdir(parents=True, exist_ok=True)
        for f in figs:
            shutil.copyfile(f, args.figures / f.name)
        (args.figures / f"{args.name}.json").write_text(json.dumps(compact(summary), indent=1, ensure_ascii=False))
    for r in summary["runs"]:
        dmin = min(x["min_deflection_over_half_backlash_all_meshes"] for x in r["results"])
        nsep = sum(x["teeth_separate"] for x in r["results"])
        print(f"μ_d = {r['mu_dynamic']}: sweep {r['wall_sweep_s']:.0f} s, λ₁ {r['wall_lyapunov_s']:.0f} s; "
              f"min δ/b over all values {dmin:.3f}; teeth separate at {nsep} values")
        for iv in r["intervals"]:
            print(f"  ω_h {iv['from']:.3f} – {iv['to']:.3f}: {iv['type']} ({iv['n_values']} values)")
        print("  coarse (runs of < 3 values between two runs of one type absorbed):")
        for iv in r["coarse_intervals"]:
            print(f"    ω_h {iv['from']:.3f} – {iv['to']:.3f}: {iv['type']} ({iv['n_values']} values, "
                  f"{iv['absorbed']} absorbed)")
        ag = r["paper_agreement"]
        print("  agreement with the paper's intervals: " + ", ".join(
            f"{a['from']:.2f}–{a['to']:.2f} {a['paper']} {a['agree']}/{a['n_values']}" for a in ag))
    print(f"wrote {', '.join(map(str, figs))} and {args.out / (args.name + '.json')} in {summary['wall_s']:.0f} s")
    return summary


if __name__ == "__main__":
    main()
