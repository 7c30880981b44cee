"""Property-based robustness tests (hypothesis) over random valid designs.

- Geometry invariants of involute pairs: r_b = r cos α; a′ cos α′ = a cos α with
  inv α′ = inv α + 2 tan α (x₁ + x₂)/(z₁ + z₂) (e.g. Maitra, *Handbook of Gear Design*, 1994,
  ch. 1); the contact ratio from its closed form ε = [√(r_a1² − r_b1²) + √(r_a2² − r_b2²) −
  a′ sin α′] / (π m cos α).
- Mesh stiffness (potential-energy method) positive and periodic in the driving-gear angle with
  the mesh period 2π/z₁.
- Load-sharing coefficient ≥ 1, = 1 exactly for equal planets (a maximum over planets of loads
  whose mean is 1), on random forces and on the quasi-static solution with random pin errors.
- Damping never creates energy: the velocity-dependent part of the model's forces (bearing,
  support and contact-dependent mesh damping; gyroscopic terms do no work) has power ≤ 0 at any
  state, q̇ᵀ[f(q, q̇) − f(q, 0) − (C + G) q̇] ≤ 0.
- Results identical run to run (the same static solve twice, bit for bit).

Lean by design: few examples, ``deadline=None``, the small lumped stage of Lin & Parker 1999, so
each compiled function is reused across examples.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from gearjax import analysis, builders, dynamics, energy_method, geometry, static

FEW = settings(max_examples=8, deadline=None, derandomize=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _inv(a):
    return math.tan(a) - a


def _valid_pair(z1, z2, x1, x2, alpha_deg, module_mm=4.0, width_mm=30.0):
    a = math.radians(alpha_deg)
    g1 = geometry.Gear(z1, module_mm * 1e-3, a, x1, width_mm * 1e-3)
    g2 = geometry.Gear(z2, module_mm * 1e-3, a, x2, width_mm * 1e-3)
    pair = geometry.GearPair(g1, g2)
    try:
        geometry.check_pair(pair)
    except ValueError:
        return None
    return pair


pairs = st.builds(lambda z1, dz, x1, x2, al: (z1, z1 + dz, x1, x2, al),
                  st.integers(14, 40), st.integers(0, 60), st.floats(0.0, 0.6), st.floats(-0.2, 0.6),
                  st.sampled_from([17.5, 20.0, 22.5, 25.0]))


@FEW
@given(pairs)
def test_involute_pair_invariants(p):
    z1, z2, x1, x2, al = p
    pair = _valid_pair(z1, z2, x1, x2, al)
    assume(pair is not None)
    m, a = 4e-3, math.radians(al)
    g1, g2 = pair.gear1, pair.gear2
    for g, z in ((g1, z1), (g2, z2)):
        assert float(g.reference_radius) == pytest.approx(m * z / 2, rel=1e-12)
        assert float(g.base_radius) == pytest.approx(m * z / 2 * math.cos(a), rel=1e-12)
    ap = float(pair.operating_pressure_angle)
    assert _inv(ap) == pytest.approx(_inv(a) + 2 * math.tan(a) * (x1 + x2) / (z1 + z2), rel=1e-9, abs=1e-12)
    a_ref = m * (z1 + z2) / 2
    assert float(pair.centre_distance) * math.cos(ap) == pytest.approx(a_ref * math.cos(a), rel=1e-10)
    ra1, ra2 = float(g1.tip_radius), float(g2.tip_radius)
    rb1, rb2 = float(g1.base_radius), float(g2.base_radius)
    eps = (math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - float(pair.centre_distance) * math.sin(ap)) \
        / (math.pi * m * math.cos(a))
    assert float(pair.contact_ratio) == pytest.approx(eps, rel=1e-9)
    assert 1.0 <= eps < 2.5


@settings(max_examples=4, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(pairs, st.floats(0.05, 0.95))
def test_mesh_stiffness_positive_and_periodic(p, frac):
    """k(θ + j·2π/z₁) = k(θ); θ is drawn off the zone boundaries (k jumps there between single and
    double contact, where a rounding of θ may pick either side)."""
    z1, z2, x1, x2, al = p
    pair = _valid_pair(z1, z2, x1, x2, al)
    assume(pair is not None)
    period = 2 * math.pi / z1
    theta = (np.array([0.0, 0.3137, 0.6271]) + frac) * period
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # fillet-foundation fit range notes
        k0 = np.asarray(energy_method.mesh_stiffness(pair, theta, energy_method.Material()))
        k1 = np.asarray(energy_method.mesh_stiffness(pair, theta + period, energy_method.Material()))
        k3 = np.asarray(energy_method.mesh_stiffness(pair, theta + 3 * period, energy_method.Material()))
    assert np.all(k0 > 1e8) and np.all(k0 < 1e11)  # positive, of the order of 14 N/(mm µm) × 30 mm
    np.testing.assert_allclose(k1, k0, rtol=1e-9)
    np.testing.assert_allclose(k3, k0, rtol=1e-9)


@FEW
@given(st.lists(st.floats(1.0, 1e5), min_size=4, max_size=4))
def test_load_sharing_coefficient_at_least_one(forces):
    f = np.asarray(forces)
    ls = analysis.load_sharing_from_forces(f[None, :], definition="instantaneous", temperature=1e-6)
    k = float(np.max(np.asarray(ls.curve)))
    assert k >= 1.0 - 1e-9
    assert k == pytest.approx(f.max() / f.mean(), rel=1e-5)
    same = analysis.load_sharing_from_forces(np.full((1, f.size), f[0]), definition="instantaneous", temperature=1e-6)
    assert float(np.max(np.asarray(same.curve))) == pytest.approx(1.0, abs=1e-6)


@pytest.fixture(scope="module")
def lumped():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return builders.load_lumped_stage_preset


@settings(max_examples=4, deadline=None, derandomize=True, suppress_health_check=list(HealthCheck))
@given(st.lists(st.floats(-8.0, 8.0), min_size=3, max_size=3))
def test_static_load_sharing_at_least_one_and_reproducible(lumped, pins_um):
    pins = np.zeros((3, 2))
    pins[:, 0] = np.asarray(pins_um) * 1e-6
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, _ = lumped("lin-parker-1999", n_planets=3, pin_errors=pins, input_torque=2000.0)
        a_res, a = static.static_load_sharing(model, n_points=4, period=1.0)
        b_res, b = static.static_load_sharing(model, n_points=4, period=1.0)
    assert float(a.max) >= 1.0 - 1e-9
    shares = np.mean(np.asarray(a.per_planet), axis=0)
    assert np.mean(shares) == pytest.approx(1.0, rel=1e-9)  # shares average to one (load balance)
    # run to run: bit-identical
    np.testing.assert_array_equal(np.asarray(a_res.q), np.asarray(b_res.q))
    np.testing.assert_array_equal(np.asarray(a.curve), np.asarray(b.curve))


@FEW
@given(st.floats(0.0, 0.3), st.integers(0, 2**31 - 1), st.sampled_from(["none", "deadzone", "smooth"]))
def test_damping_never_creates_energy(lumped, zeta, seed, law):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, _ = lumped("lin-parker-1999", n_planets=3, damping_ratio=zeta, backlash=5e-6, backlash_law=law,
                          gyroscopic=True, carrier_speed=50.0)
    rng = np.random.default_rng(seed)
    n = model.n_dofs
    q = rng.normal(scale=1e-5, size=n)
    qd = rng.normal(scale=1e-2, size=n)
    t = float(rng.uniform(0, 1))
    f_v = np.asarray(dynamics.generalised_force(model, t, q, qd)) - np.asarray(dynamics.generalised_force(model, t, q, 0 * qd))
    lin = (np.asarray(model.damping) + np.asarray(model.gyroscopic)) @ qd
    power = float(qd @ (f_v - lin))
    scale = float(np.abs(qd) @ np.abs(np.asarray(model.damping)) @ np.abs(qd)) + 1e-30
    assert power <= 1e-9 * scale
    assert float(qd @ np.asarray(model.gyroscopic) @ qd) == pytest.approx(0.0, abs=1e-9 * scale)  # G = −Gᵀ: no work
