"""Quasi-static load sharing: mesh equilibrium with contact loss at a sequence of times.

At each instant t (a carrier/mesh position) solve the nonlinear equilibrium

    R(q) = (K_s − K_Ω) q − Σ_families f_static(t, q) = 0

for q: the meshes give −Vᵀ [ k(t) ⊙ g(V q + e(t)) ] with g the backlash law (exact dead zone or
smooth; contact is lost where |δ| < b), the loads give the constant load f0 = `model.load_const`,
and any further force family its :meth:`~gearjax.forces.ForceFamily.static_force` (zero-velocity
force). The centripetal softening K_Ω is included (it is zero unless the builder switched it on);
damping and inertia are absent (quasi-static).

Solver: damped Newton (backtracking on ‖R‖, Armijo constant 1e-4, up to 30 halvings) in a
``lax.while_loop`` with a fixed iteration cap, one time after another (``lax.map``), wrapped in
``jax.lax.custom_root`` so derivatives with respect to model parameters come from the implicit
function theorem (not from unrolling). For the exact dead zone R is piecewise linear and Newton
behaves like an active-set method (a few iterations). When R is linear (law "none" and no force
family beyond the meshes and loads, e.g. no clutch) and no `q0` is given, Newton's start, one linear
solve per time, is already the answer; it is then taken without compiling the Newton loop
(iterations 0, Newton's own convergence test; derivatives of that solve are the implicit ones), and
Newton runs only where round-off fails the test. The result records convergence per time and
:func:`static_equilibrium` raises ``RuntimeError`` if any time did not converge (unless
``check=False``).

Rigid-body modes (a singular K, e.g. an unconstrained torsional train): the null space N of the
static stiffness K̄ = K_s − K_Ω + Σ_families K_static (Vᵀ diag(k̄) V for the meshes; a stuck
clutch's stick spring) is found by an eigen-decomposition; the load must be
self-equilibrated (‖Nᵀ f0‖ ≤ 1e-8 ‖f0‖, else ``ValueError``), and the Newton systems are solved with
J + N Nᵀ, which is non-singular and leaves the iterate in the complement of N (the rigid-body
position is fixed at zero). Additional contact-loss singularities (a member that loses every
contact) are regularised by 1e-12·diag(K̄).
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Bool, Float, Int

from .analysis import LoadSharing, load_sharing
from .dynamics import is_concrete, mesh_stiffness, transmission_error, validate_model
from .model import GearTrainModel

__all__ = ["StaticResult", "static_equilibrium", "static_load_sharing", "rigid_body_modes"]


class StaticResult(eqx.Module):
    """Quasi-static equilibria at times `ts` (T,) [s].

    - `q`: (T, n); `mesh_deflection`: (T, m) δ = V q + e [m]; `mesh_force`: (T, m) the drive-flank
      minus the back-flank force [N] (k g(δ) in a torsional model, where the back line is −V).
    - `converged`: (T,) bool; `iterations`: (T,) Newton iterations; `residual`: (T,) ‖R‖_∞ / scale.
    - `in_contact`: (T, m) either flank touching: δ > b or δ' = V' q − e > b (V' the back rows).
    """

    ts: Float[Array, " T"]
    q: Float[Array, "T n"]
    mesh_deflection: Float[Array, "T m"]
    mesh_force: Float[Array, "T m"]
    converged: Bool[Array, " T"]
    iterations: Int[Array, " T"]
    residual: Float[Array, " T"]
    in_contact: Bool[Array, "T m"]


def rigid_body_modes(model: GearTrainModel, rel_tol: float = 1e-9) -> Array:
    """Orthonormal null space (n, r) of the mean stiffness K̄ (concrete models)."""
    kbar = np.asarray(
        model.static_stiffness_matrix(), dtype=float
    )
    # scale to unit diagonal so mixed units (m, rad) do not hide a mode
    d = np.sqrt(np.maximum(np.abs(np.diag(kbar)), 1e-300))
    ks = kbar / d[:, None] / d[None, :]
    lam, vec = np.linalg.eigh(0.5 * (ks + ks.T))
    null = vec[:, np.abs(lam) <= rel_tol * np.max(np.abs(lam))]
    # back to physical coordinates: K̄ φ = 0 ⇔ ks (d φ) = 0
    if null.shape[1] == 0:
        return jnp.zeros((kbar.shape[0], 0))
    phys = null / d[:, None]
    qmat, _ = np.linalg.qr(phys)
    return jnp.asarray(qmat)


def _projector(model: GearTrainModel, rel_tol: float = 1e-9) -> Array:
    """N Nᵀ scaled to K̄'s magnitude, computed with fixed shapes (works under tracing)."""
    mdl = jax.lax.stop_gradient(model)
    kbar = mdl.static_stiffness_matrix()
    d = jnp.sqrt(jnp.maximum(jnp.abs(jnp.diag(kbar)), jnp.finfo(kbar.dtype).tiny))
    ks = kbar / d[:, None] / d[None, :]
    lam, vec = jnp.linalg.eigh(0.5 * (ks + ks.T))
    mask = (jnp.abs(lam) <= rel_tol * jnp.max(jnp.abs(lam))).astype(float)
    # null vectors in physical coordinates: φ = D⁻¹ v; add D (v vᵀ) D so J + P stays well scaled
    p = (d[:, None] * vec) * mask @ (d[:, None] * vec).T
    return p


def static_equilibrium(
    model: GearTrainModel,
    ts: ArrayLike | None = None,
    *,
    n_points: int = 32,
    period: float | None = None,
    law: str | None = None,
    sharpness: float | None = None,
    tol: float = 1e-11,
    max_iter: int = 60,
    q0: ArrayLike | None = None,
    check: bool = True,
) -> StaticResult:
    """Quasi-static equilibrium with contact loss at times `ts` [s].

    **Arguments:**

    - `ts`: times [s]; default `n_points` uniform over one `period` (default the slowest mesh
      period), endpoint excluded; a model whose meshes all have zero frequency (lumped, constant
      stiffness) is time-invariant and gets the single time t = 0.
    - `law`: backlash law to use: None (the model's), "none", "deadzone" or "smooth"
      (`sharpness` s sets the smooth law's width to b_j / s instead of the model's width).
    - `tol`: convergence when ‖R‖_∞ ≤ tol · (‖f0‖_∞ + ‖|K̄| |q|‖_∞ + ‖Vᵀ k̄ e‖_∞);
      `max_iter`: Newton iteration cap.
    - `q0`: initial guess (n,) (default: the linear solution at each time, no backlash).
    - `check`: raise ``RuntimeError`` if any time did not converge.
    """
    validate_model(model)
    law = model.backlash_law if law is None else law
    if law not in ("none", "deadzone", "smooth"):
        raise ValueError(f"`law` must be 'none', 'deadzone' or 'smooth'; got {law!r}.")
    if sharpness is None:
        width = model.mesh_backlash_width
    else:
        sh = jnp.asarray(sharpness, dtype=float)
        if is_concrete(sh):
            shv = float(np.asarray(sh))
            if not (np.isfinite(shv) and shv > 0):
                raise ValueError(f"`sharpness` must be finite and > 0 for the smooth law; got {shv}.")
        if law == "smooth" and is_concrete(model) and not np.all(np.asarray(model.mesh_backlash) > 0):
            raise ValueError("`mesh_backlash` must be > 0 on every mesh to use a relative `sharpness`.")
        width = model.mesh_backlash / sh
    if not (tol > 0) or not (int(max_iter) > 0):
        raise ValueError("`tol` and `max_iter` must be > 0.")
    if ts is None:
        if not (int(n_points) > 0):
            raise ValueError(f"`n_points` must be > 0; got {n_points}.")
        if period is None:
            if model.n_meshes == 0:
                raise ValueError("Give `ts` or `period` for a model without meshes.")
            fmin = jnp.min(model.mesh_frequency)
            if is_concrete(fmin) and not float(fmin) > 0:
                if float(jnp.max(model.mesh_frequency)) > 0:
                    raise ValueError(
                        "Some meshes have zero `mesh_frequency` and others not: give `ts` or `period` [s]."
                    )
                ts = jnp.zeros((1,))  # time-invariant: one equilibrium
            else:
                period = 1.0 / fmin
                if is_concrete(fmin):
                    from .solve import warn_short_window

                    warn_short_window(model, float(period), "static_equilibrium (default window: one mesh period)")
        if ts is None:
            ts = jnp.asarray(period) * jnp.arange(int(n_points)) / int(n_points)
    ts = jnp.atleast_1d(jnp.asarray(ts, dtype=float))

    if is_concrete(model):
        check_rest_balance(model, ts[0])
    outs = None
    if is_linear_static(model, law) and q0 is None:  # Newton would stop at its start: not compiled
        outs = _linear_core(model, ts, width, float(tol))
        if is_concrete(outs[3]) and not np.all(np.asarray(outs[3])):
            outs = None  # round-off above the tolerance somewhere: let Newton iterate
    if outs is None:
        outs = _static_core(model, ts, q0, law, width, float(tol), int(max_iter))
    q, it, res, done, delta, force, in_contact = outs
    out = StaticResult(
        ts=ts, q=q, mesh_deflection=delta, mesh_force=force, converged=done,
        iterations=it, residual=res, in_contact=in_contact,
    )
    if check and is_concrete(done):
        bad = ~np.asarray(done)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise RuntimeError(
                f"Static equilibrium did not converge at {int(bad.sum())} of {bad.size} times "
                f"(first at t = {float(ts[i]):.6g} s, relative residual {float(res[i]):.3g}, "
                f"{int(it[i])} iterations; `max_iter` = {max_iter}). Try law='smooth', a larger "
                "`max_iter` or a looser `tol`."
            )
    return out


def check_rest_balance(model: GearTrainModel, t0) -> None:
    """``ValueError`` when K̄ is singular (rigid-body modes) and the static load at rest
    (:func:`_rest_load` at `t0` [s]) is not self-equilibrated: its component on a unit-norm mode
    exceeds 1e-8 of its norm, so no static equilibrium exists (concrete models)."""
    nmat = np.asarray(rigid_body_modes(model))
    if nmat.shape[1]:
        f0n = np.asarray(_rest_load(model, t0))
        unbalanced = np.abs(nmat.T @ f0n)
        if np.any(unbalanced > 1e-8 * max(np.linalg.norm(f0n), 1e-300)):
            raise ValueError(
                "The stiffness is singular (rigid-body modes) and the static load (`load_const` plus "
                "constant element forces) is not "
                f"self-equilibrated: its component on the rigid-body modes is {unbalanced}. "
                "Ground a member (support stiffness) or balance the torques."
            )


def _linear_solution(model, t, kmat, proj, reg):
    """q solving (K_s − K_Ω + Vᵀ diag(k(t)) V + P + reg) q = f0 − Vᵀ (k(t) ⊙ e(t)): the equilibrium
    of the linear mesh law at `t` (no backlash), with the rigid-body projector P of
    :func:`_projector`; Newton's start, and the whole answer when every law is linear."""
    v = model.mesh_rows
    k = mesh_stiffness(model, t)
    e, _ = transmission_error(model, t)
    kt = kmat + v.T @ (k[:, None] * v) + proj + reg
    return jnp.linalg.solve(kt, model.load_const - v.T @ (k * e))


def _regularisers(model):
    """(K_s − K_Ω, P, 1e-12·diag|K̄|): the static solve's stiffness, projector and regulariser.
    P and the regulariser are constants to derivatives (as in Newton's implicit derivative, where
    they only fix the solve), so the derivative of the linear solve is the implicit one."""
    kmat = model.stiffness - model.centripetal
    reg = jax.lax.stop_gradient(1e-12 * jnp.diag(jnp.abs(jnp.diag(model.static_stiffness_matrix()))))
    return kmat, _projector(model), reg


def is_linear_static(model: GearTrainModel, law: str | None = None) -> bool:
    """True when the static residual is linear in q: the backlash law `law` (default the model's)
    is "none" and there is no force family beyond the meshes and the loads (a clutch or tooth
    friction has its own static force)."""
    return (model.backlash_law if law is None else law) == "none" and not model.elements


@eqx.filter_jit
def linear_start(model: GearTrainModel, t0) -> Array:
    """The static equilibrium at `t0` [s] of a model whose laws are all linear
    (:func:`is_linear_static`): one linear solve, the point :func:`static_equilibrium`'s Newton
    starts from, and stops at with no iteration when that residual (round-off) is within its
    tolerance. As a constant (``stop_gradient``): the start of a simulation."""
    mdl = jax.lax.stop_gradient(model)
    kmat, proj, reg = _regularisers(mdl)
    return jax.lax.stop_gradient(_linear_solution(mdl, jnp.asarray(t0, dtype=float), kmat, proj, reg))


@eqx.filter_jit
def _rest_load(model, t0):
    """The load at rest, in one compiled program: the constant loads plus the families' static
    forces at zero deflection (e.g. a slipping clutch's friction torque), what the rigid-body modes
    must see balanced."""
    zero, ctx = jnp.zeros(model.n_dofs), {}
    return sum(fam.static_force(t0, zero, ctx) for fam in model.families[1:])


@eqx.filter_jit
def _static_core(model, ts, q0, law: str, width, tol: float, max_iter: int):
    """Damped Newton per time (lax.map), implicit derivatives via custom_root."""
    kmat, proj, reg = _regularisers(model)
    kbar_abs = _kbar_abs(model, kmat)

    def solve_at(t, qinit):
        resid, tolerance = _residual_and_tolerance(model, t, law, width, tol, kmat, kbar_abs)

        def newton(f, x0):
            # f is traced three times (start, value-and-Jacobian, line search), not six (a 12 %
            # smaller program on a floating-sun stage); the value rides along as jacfwd's aux
            def value_twice(x):
                r = f(x)
                return r, r

            f_and_jac = jax.jacfwd(value_twice, has_aux=True)

            def cond(state):
                x, it, r, done = state
                return (~done) & (it < max_iter)

            def body(state):
                x, it, r, _ = state
                jmat, fx = f_and_jac(x)
                dx = jnp.linalg.solve(jmat + proj + reg, -fx)
                r0 = jnp.max(jnp.abs(fx))

                # backtracking from the full step (a = 1 on the first pass), halving up to 30 times
                def ls_cond(s):
                    a, rn, k_ = s
                    return (k_ < 0) | ((rn > (1 - 1e-4 * a) * r0) & (k_ < 30))

                def ls_body(s):
                    a, _, k_ = s
                    a = 0.5 * a
                    return a, jnp.max(jnp.abs(f(x + a * dx))), k_ + 1

                a, rn, _ = jax.lax.while_loop(ls_cond, ls_body, (jnp.asarray(2.0), jnp.asarray(jnp.inf), -1))
                xn = x + a * dx
                return xn, it + 1, rn, rn <= tolerance(xn)

            r_init = jnp.max(jnp.abs(f(x0)))
            state = (x0, jnp.asarray(0), r_init, r_init <= tolerance(x0))
            x, it, r, done = jax.lax.while_loop(cond, body, state)
            # float aux only: custom_root's JVP rule mishandles integer/bool aux (float0 tangents)
            return x, jax.lax.stop_gradient(jnp.stack([it.astype(float), r, done.astype(float)]))

        def tangent_solve(g, y):
            jm = jax.jacfwd(g)(jnp.zeros_like(y))
            return jnp.linalg.solve(jm + proj + reg, y)

        q, aux = jax.lax.custom_root(resid, qinit, newton, tangent_solve, has_aux=True)
        it, r, done = aux[0].astype(int), aux[1], aux[2] > 0.5
        return q, it, jax.lax.stop_gradient(r / tolerance(q) * tol), done

    if q0 is None:
        qinit = jax.lax.map(lambda t: _linear_solution(model, t, kmat, proj, reg), ts)
    else:
        qinit = jnp.broadcast_to(jnp.asarray(q0, dtype=float), (ts.shape[0], model.n_dofs))
    # lax.map, not vmap: a batched LU (jaxlib's CPU getrf splits a batch over XLA's intra-op thread
    # pool and blocks for it) deadlocked at 0 % CPU when two such solves ran at once on a 2-core
    # machine (jax 0.10.2; all pool threads waiting in ParallelBatchMap). One time point at a time
    # keeps every LU unbatched; each Newton loop also stops at its own iteration count.
    q, it, res, done = jax.lax.map(lambda a: solve_at(*a), (ts, qinit))
    return (q, it, res, done) + _contact_outputs(model, ts, q, law, width)


@eqx.filter_jit
def _linear_core(model, ts, width, tol: float):
    """:func:`_static_core`'s outputs for a linear static residual (law "none",
    :func:`is_linear_static`) without its Newton loop: the linear solution at each time
    (:func:`_linear_solution`, Newton's start) with Newton's own residual and convergence test, and
    zero iterations; where that test fails Newton would iterate, and the caller runs it."""
    kmat, proj, reg = _regularisers(model)
    kbar_abs = _kbar_abs(model, kmat)

    def at(t):
        q = _linear_solution(model, t, kmat, proj, reg)
        resid, tolerance = _residual_and_tolerance(model, t, "none", width, tol, kmat, kbar_abs)
        r, tl = jnp.max(jnp.abs(resid(q))), tolerance(q)
        return q, jax.lax.stop_gradient(r / tl * tol), jax.lax.stop_gradient(r <= tl)

    q, res, done = jax.lax.map(at, ts)  # lax.map, not vmap: see _static_core
    it = jnp.zeros(ts.shape, dtype=int)
    return (q, it, res, done) + _contact_outputs(model, ts, q, "none", width)


def _kbar_abs(model, kmat):
    """|K_s − K_Ω| + |V|ᵀ diag(k̄) |V|: the stiffness magnitudes of the convergence scale."""
    v = model.mesh_rows
    return jnp.abs(kmat) + jnp.abs(v).T @ (model.mesh_k_mean[:, None] * jnp.abs(v))


def _residual_and_tolerance(model, t, law: str, width, tol: float, kmat, kbar_abs):
    """The static residual R(q) = (K_s − K_Ω) q − Σ families' static forces at `t` [s], and the
    convergence bound ‖R‖_∞ ≤ tol · (‖f0‖_∞ + ‖Vᵀ (k ⊙ e)‖_∞ + ‖|K̄| |q|‖_∞)."""
    f0, v = model.load_const, model.mesh_rows
    meshes, others = model.meshes, model.families[1:]

    def resid(q):
        ctx: dict = {}
        r = kmat @ q - meshes.static_force(t, q, ctx, law=law, width=width)
        for fam in others:
            r = r - fam.static_force(t, q, ctx)
        return r

    if v.shape[0]:
        k = mesh_stiffness(model, t)
        e, _ = transmission_error(model, t)
        scale = jnp.max(jnp.abs(f0)) + jnp.max(jnp.abs(v.T @ (k * e)))
    else:
        scale = jnp.max(jnp.abs(f0))

    def tolerance(q):
        return tol * (scale + jnp.max(kbar_abs @ jnp.abs(q)) + jnp.finfo(q.dtype).tiny)

    return resid, tolerance


def _contact_outputs(model, ts, q, law: str, width):
    """(δ, drive minus back flank force, in contact) at the equilibria `q` (T, n)."""
    meshes, b = model.meshes, model.mesh_backlash
    e, _ = transmission_error(model, ts)
    delta = q @ model.mesh_rows.T + e
    # the mesh family's own drive and back flanks (a translational model's back line V' is not −V)
    (f_drive, _), (f_back, _) = meshes.flank_forces(ts, q, q, law=law, width=width, velocity=False)
    in_contact = (delta > b) | (q @ meshes.back_rows.T - e > b)
    return delta, f_drive - f_back, in_contact


def static_load_sharing(
    model: GearTrainModel,
    ts: ArrayLike | None = None,
    *,
    kind: str = "sun-planet",
    stage: int = 0,
    temperature: float = 0.01,
    definition: str | None = None,
    **kwargs,
) -> tuple[StaticResult, LoadSharing]:
    """Quasi-static equilibria (:func:`static_equilibrium`, `kwargs` forwarded) and the
    load-sharing coefficients of the `kind` planet meshes of `stage` (`definition` as in
    :func:`gearjax.analysis.load_sharing_from_forces`; None: its default)."""
    res = static_equilibrium(model, ts, **kwargs)
    extra = {} if definition is None else {"definition": definition}
    ls = load_sharing(model, res.mesh_force, kind=kind, stage=stage, temperature=temperature, **extra)
    law = kwargs.get("law") or model.backlash_law
    if law == "none" and is_concrete(ls.forces) and bool(np.any(np.asarray(ls.forces) < 0)):
        # (with a dead zone a negative force is back-flank contact: load_sharing warns of that)
        warnings.warn(
            f"a {kind} mesh carries tension (min force {float(np.min(np.asarray(ls.forces))):.4g} N): with "
            "zero backlash the mesh law is linear and cannot lose contact; give the meshes a backlash and "
            "the 'deadzone' law for contact loss", stacklevel=2)
    return res, ls
