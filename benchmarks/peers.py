"""The sweep benchmark model and its two peers, hand-written: a scipy ``solve_ivp`` loop and a numba
fixed-step RK4 ``prange`` loop. scipy and numba are bench-only extras (``pip install -e '.[bench]'``),
imported only here.

Model: a single-stage torsional planetary (2K-H), N = 4 planets equally spaced, sun input, carrier
output, ring on a stiff torsional support. Coordinates u = r θ (Lin & Parker 1999, J. Vib.
Acoust. 121, the purely rotational model; r the base radius, the planet-centre radius for the
carrier). Each mesh has the rectangular-wave stiffness of the two-speed transmission paper
(eqs 1–4) truncated to R = 5 harmonics, a dead-zone backlash on both flanks of half-gap b
(Kahraman & Singh 1990, J. Sound Vib. 142) and viscous mesh damping acting only in contact::

    δ_sn = u_s + u_n − cos α u_c,        δ_rn = u_r − u_n − cos α u_c
    F = k(t) [(δ − b)₊ − (−δ − b)₊] + c [|δ| > b] δ̇
    k(t) = k̄ + Σ_r a_r cos 2πr p + b_r sin 2πr p,   p = f t − γ,
    a_r = Δk sin(2πrw)/(πr),  b_r = Δk (1 − cos 2πrw)/(πr),  k̄ = k_low + Δk w,  w = ε − ⌊ε⌋

with the masses m_s = I_s/r_s², m_r = I_r/r_r², m_n = I_p/r_p², m_c = I_c/r_c² + N m_p, torsional
supports k_θ/r² to ground with damping ratio 0.02 (c = 2ζ√(k_θ I)/r²), and mesh damping
c = 2ζ√(k̄ / (r_A²/I_A + r_B²/I_B)) (ζ = 0.03). :func:`benchmark_model` builds the same system through
gearjax's public network API (``gearjax.network``); the peers below write it out by hand.
"""

from __future__ import annotations

import math
import time

import numpy as np

# ---- the benchmark's physical numbers (SI) ----
Z_SUN, Z_RING, N_PLANETS = 25, 71, 4
MODULE = 2e-3
ALPHA = math.radians(20.0)
R_SUN = 0.5 * MODULE * Z_SUN * math.cos(ALPHA)
R_RING = 0.5 * MODULE * Z_RING * math.cos(ALPHA)
Z_PLANET = (Z_RING - Z_SUN) // 2
R_PLANET = 0.5 * MODULE * Z_PLANET * math.cos(ALPHA)
R_CARRIER = 0.5 * MODULE * (Z_SUN + Z_PLANET)
I_SUN, I_RING, I_CARRIER, I_PLANET, M_PLANET = 2e-4, 5e-3, 3e-3, 1e-5, 0.1
K_SUN_SHAFT, K_RING_U, K_CARRIER_SHAFT = 2e3, 1e9, 5e4  # N m/rad, N/m, N m/rad
SUPPORT_ZETA, MESH_ZETA = 0.02, 0.03
SUN_MESH = (4e8, 2e8, 1.6)    # k_low, Δk [N/m], contact ratio ε
RING_MESH = (5e8, 2.5e8, 1.7)
BACKLASH = 5e-6  # half-gap [m]
T_SUN = 100.0  # N m
T_CARRIER = -T_SUN * (1 + Z_RING / Z_SUN)
R_HARM = 5
F_LOW, F_HIGH = 1500.0, 4800.0  # swept mesh frequencies [Hz] (3.2× range)


def sun_phase(n):
    return (n * Z_SUN / N_PLANETS) % 1.0


def ring_phase(n):
    return (n * Z_RING / N_PLANETS) % 1.0 + 0.3


def benchmark_model(frequency: float = 2000.0):
    """The benchmark through gearjax's network API (Body/Support/Mesh/Load/Network + assemble)."""
    import gearjax.network as nw
    from gearjax.mesh_forms import RectangularWaveStiffness

    bodies = [nw.Body("s", "sun", inertia=I_SUN, radius=R_SUN),
              nw.Body("r", "ring", inertia=I_RING, radius=R_RING),
              nw.Body("c", "carrier", inertia=I_CARRIER, radius=R_CARRIER)]
    for n in range(N_PLANETS):
        bodies.append(nw.Body(f"p{n}", "planet", mass=M_PLANET, inertia=I_PLANET, radius=R_PLANET,
                              orbit_radius=R_CARRIER, angle=2 * math.pi * n / N_PLANETS, carrier="c",
                              planet_index=n))
    supports = [nw.Support("ks", "s", k_theta=K_SUN_SHAFT), nw.Support("kr", "r", k_u=K_RING_U),
                nw.Support("kc", "c", k_theta=K_CARRIER_SHAFT)]
    ks, kr = RectangularWaveStiffness(*SUN_MESH), RectangularWaveStiffness(*RING_MESH)
    meshes = []
    for n in range(N_PLANETS):
        meshes.append(nw.Mesh(f"sp{n}", "s", f"p{n}", stiffness=ks, frequency=frequency, phase=sun_phase(n),
                              damping_ratio=MESH_ZETA, backlash=BACKLASH, pressure_angle=ALPHA))
        meshes.append(nw.Mesh(f"rp{n}", "r", f"p{n}", stiffness=kr, frequency=frequency, phase=ring_phase(n),
                              damping_ratio=MESH_ZETA, backlash=BACKLASH, pressure_angle=ALPHA))
    loads = [nw.Load("s", value=T_SUN), nw.Load("c", value=T_CARRIER)]
    net = nw.Network(bodies, supports, meshes, loads, support_damping_ratio=SUPPORT_ZETA)
    return nw.assemble(net, backlash_law="deadzone", n_harmonics=R_HARM)


# --------------------------------------------------------------------------------------------
# hand-written parameters (no gearjax)
# --------------------------------------------------------------------------------------------


def _series(k_low, dk, eps):
    w = eps - math.floor(eps)
    r = np.arange(1, R_HARM + 1)
    a = dk * np.sin(2 * np.pi * r * w) / (np.pi * r)
    b = dk * (1 - np.cos(2 * np.pi * r * w)) / (np.pi * r)
    return k_low + dk * w, a, b


def hand_parameters():
    """Every number of the equations above, computed by hand: a flat float64 vector `P` and the
    stiffness-series/phase arrays."""
    N = N_PLANETS
    ms, mr, mp = I_SUN / R_SUN**2, I_RING / R_RING**2, I_PLANET / R_PLANET**2
    mc = I_CARRIER / R_CARRIER**2 + N * M_PLANET
    ks = K_SUN_SHAFT / R_SUN**2
    kt_ring = K_RING_U * R_RING**2
    kr = K_RING_U
    kc = K_CARRIER_SHAFT / R_CARRIER**2
    cs = 2 * SUPPORT_ZETA * math.sqrt(K_SUN_SHAFT * I_SUN) / R_SUN**2
    cr = 2 * SUPPORT_ZETA * math.sqrt(kt_ring * I_RING) / R_RING**2
    cc = 2 * SUPPORT_ZETA * math.sqrt(K_CARRIER_SHAFT * I_CARRIER) / R_CARRIER**2
    k0s, as_, bs = _series(*SUN_MESH)
    k0r, ar, br = _series(*RING_MESH)
    c_sp = 2 * MESH_ZETA * math.sqrt(k0s / (R_SUN**2 / I_SUN + R_PLANET**2 / I_PLANET))
    c_rp = 2 * MESH_ZETA * math.sqrt(k0r / (R_RING**2 / I_RING + R_PLANET**2 / I_PLANET))
    P = np.array([ms, mr, mc, mp, ks, kr, kc, cs, cr, cc, c_sp, c_rp, BACKLASH, math.cos(ALPHA),
                  T_SUN / R_SUN, T_CARRIER / R_CARRIER, k0s, k0r])
    ser = np.stack([as_, bs, ar, br])  # (4, R)
    gam = np.stack([[sun_phase(n) for n in range(N)], [ring_phase(n) for n in range(N)]])  # (2, N)
    return P, ser, gam


# --------------------------------------------------------------------------------------------
# numpy right-hand side (scipy peer)
# --------------------------------------------------------------------------------------------


def rhs_numpy(t, y, f, P, ser, gam):
    N = N_PLANETS
    ms, mr, mc, mp, ks, kr, kc, cs, cr, cc, c_sp, c_rp, b, ca, Fs, Fc, k0s, k0r = P
    us, ur, uc, up = y[0], y[1], y[2], y[3:3 + N]
    vs, vr, vc, vp = y[3 + N], y[4 + N], y[5 + N], y[6 + N:]
    r = np.arange(1, R_HARM + 1)
    th_s = 2 * np.pi * np.outer(np.mod(f * t - gam[0], 1.0), r)
    th_r = 2 * np.pi * np.outer(np.mod(f * t - gam[1], 1.0), r)
    k_s = k0s + np.cos(th_s) @ ser[0] + np.sin(th_s) @ ser[1]
    k_r = k0r + np.cos(th_r) @ ser[2] + np.sin(th_r) @ ser[3]
    d_s = us + up - ca * uc
    d_r = ur - up - ca * uc
    dd_s = vs + vp - ca * vc
    dd_r = vr - vp - ca * vc
    F_s = k_s * (np.maximum(d_s - b, 0) - np.maximum(-d_s - b, 0)) + c_sp * (np.abs(d_s) > b) * dd_s
    F_r = k_r * (np.maximum(d_r - b, 0) - np.maximum(-d_r - b, 0)) + c_rp * (np.abs(d_r) > b) * dd_r
    a_s = (Fs - ks * us - cs * vs - F_s.sum()) / ms
    a_r = (-kr * ur - cr * vr - F_r.sum()) / mr
    a_c = (Fc - kc * uc - cc * vc + ca * (F_s.sum() + F_r.sum())) / mc
    a_p = (-F_s + F_r) / mp
    return np.concatenate([y[3 + N:], [a_s, a_r, a_c], a_p])


def scipy_loop(freqs, q0s, *, n_transient, n_periods, rtol, atol, method="RK45"):
    """One ``scipy.integrate.solve_ivp`` call per frequency; Poincaré samples from its dense output
    at t_s + kT. Returns (q samples (S, P, n), seconds per frequency, steps per frequency)."""
    from scipy.integrate import solve_ivp

    P, ser, gam = hand_parameters()
    n = 3 + N_PLANETS
    out, nfev = [], []
    t0 = time.perf_counter()
    for f, q0 in zip(freqs, q0s):
        T = 1.0 / f
        ts = (n_transient + np.arange(n_periods)) * T
        y0 = np.concatenate([q0, np.zeros(n)])
        sol = solve_ivp(rhs_numpy, (0.0, (n_transient + n_periods) * T), y0, method=method, t_eval=ts,
                        rtol=rtol, atol=atol, args=(float(f), P, ser, gam))
        if sol.status != 0:
            raise RuntimeError(f"solve_ivp failed at f = {f}: {sol.message}")
        out.append(sol.y[:n].T)
        nfev.append(sol.nfev)
    dt = (time.perf_counter() - t0) / len(freqs)
    return np.stack(out), dt, np.asarray(nfev)


# --------------------------------------------------------------------------------------------
# numba fixed-step RK4 over frequencies with prange
# --------------------------------------------------------------------------------------------

_NUMBA = {}


def _numba_kernel():
    if "k" in _NUMBA:
        return _NUMBA["k"]
    import numba

    N = N_PLANETS
    R = R_HARM

    @numba.njit(inline="always")
    def stiff(t, f, P, ser, gam, k_s, k_r):
        k0s, k0r = P[16], P[17]
        for n in range(N):
            for side in range(2):
                p = f * t - gam[side, n]
                p = p - math.floor(p)
                th = 2.0 * math.pi * p
                c1, s1 = math.cos(th), math.sin(th)
                c, s = c1, s1
                k = k0s if side == 0 else k0r
                for r in range(R):
                    k += ser[2 * side, r] * c + ser[2 * side + 1, r] * s
                    c, s = c * c1 - s * s1, s * c1 + c * s1
                if side == 0:
                    k_s[n] = k
                else:
                    k_r[n] = k

    @numba.njit(inline="always")
    def accel(y, k_s, k_r, P, out):
        ms, mr, mc, mp, ks, kr, kc = P[0], P[1], P[2], P[3], P[4], P[5], P[6]
        cs, cr, cc, c_sp, c_rp, b, ca, Fs, Fc = P[7], P[8], P[9], P[10], P[11], P[12], P[13], P[14], P[15]
        us, ur, uc = y[0], y[1], y[2]
        vs, vr, vc = y[3 + N], y[4 + N], y[5 + N]
        sum_s = 0.0
        sum_r = 0.0
        for n in range(N):
            up, vp = y[3 + n], y[6 + N + n]
            d = us + up - ca * uc
            dd = vs + vp - ca * vc
            F = k_s[n] * (max(d - b, 0.0) - max(-d - b, 0.0))
            if d > b or d < -b:
                F += c_sp * dd
            d2 = ur - up - ca * uc
            dd2 = vr - vp - ca * vc
            F2 = k_r[n] * (max(d2 - b, 0.0) - max(-d2 - b, 0.0))
            if d2 > b or d2 < -b:
                F2 += c_rp * dd2
            sum_s += F
            sum_r += F2
            out[6 + N + n] = (-F + F2) / mp
        out[3 + N] = (Fs - ks * us - cs * vs - sum_s) / ms
        out[4 + N] = (-kr * ur - cr * vr - sum_r) / mr
        out[5 + N] = (Fc - kc * uc - cc * vc + ca * (sum_s + sum_r)) / mc
        for i in range(3 + N):
            out[i] = y[3 + N + i]

    @numba.njit(parallel=True)
    def sweep(freqs, spp, y0s, n_tr, n_p, P, ser, gam):
        S = freqs.shape[0]
        nn = 2 * (3 + N)
        out = np.empty((S, n_p, nn))
        for l in numba.prange(S):
            f = freqs[l]
            h = 1.0 / f / spp[l]
            y = y0s[l].copy()
            yt = np.empty(nn)
            a1, a2, a3, a4 = np.empty(nn), np.empty(nn), np.empty(nn), np.empty(nn)
            ks0, kr0 = np.empty(N), np.empty(N)
            ksh, krh = np.empty(N), np.empty(N)
            ks1, kr1 = np.empty(N), np.empty(N)
            stiff(0.0, f, P, ser, gam, ks0, kr0)
            i = 0
            for per in range(n_tr + n_p):
                if per >= n_tr:
                    out[l, per - n_tr] = y
                for j in range(spp[l]):
                    t = i * h
                    stiff(t + 0.5 * h, f, P, ser, gam, ksh, krh)
                    stiff(t + h, f, P, ser, gam, ks1, kr1)
                    accel(y, ks0, kr0, P, a1)
                    for q in range(nn):
                        yt[q] = y[q] + 0.5 * h * a1[q]
                    accel(yt, ksh, krh, P, a2)
                    for q in range(nn):
                        yt[q] = y[q] + 0.5 * h * a2[q]
                    accel(yt, ksh, krh, P, a3)
                    for q in range(nn):
                        yt[q] = y[q] + h * a3[q]
                    accel(yt, ks1, kr1, P, a4)
                    for q in range(nn):
                        y[q] = y[q] + (h / 6.0) * (a1[q] + 2.0 * a2[q] + 2.0 * a3[q] + a4[q])
                    for n in range(N):  # k at t + h is k at the next step's start
                        ks0[n] = ks1[n]
                        kr0[n] = kr1[n]
                    i += 1
        return out

    _NUMBA["k"] = sweep
    return sweep


def numba_sweep(freqs, spp, q0s, *, n_transient, n_periods):
    """Fixed-step RK4 (h = T / spp per frequency), Poincaré samples (S, P, 2n) of (q, q̇); the
    frequencies run in parallel (``numba.prange``). Returns (samples, seconds)."""
    sweep = _numba_kernel()
    P, ser, gam = hand_parameters()
    n = 3 + N_PLANETS
    y0s = np.concatenate([np.asarray(q0s, dtype=float), np.zeros((len(freqs), n))], axis=1)
    t0 = time.perf_counter()
    out = sweep(np.asarray(freqs, dtype=float), np.asarray(spp, dtype=np.int64), y0s, int(n_transient),
                int(n_periods), P, ser, gam)
    return out, time.perf_counter() - t0
