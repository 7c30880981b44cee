"""Suite-wide pytest set-up: the modules with the longest tests (mostly solver compilations of
gradient checks) are scheduled first, so that with ``pytest -n 2`` the two workers do not end on a
long test each other waits for. Order within a module is kept (module fixtures are set up once)."""

from __future__ import annotations

# longest first, from `make test`'s --durations report
LONG_MODULES = (
    "test_profile_shift_grad.py",
    "test_gradients.py",
    "test_integration_dynamics.py",
    "test_sweep.py",
    "test_cli_dynamics.py",
    "test_multistage.py",
    "test_sharding.py",
    "test_stiffness_forms_from_pair.py",
    "test_cli_trains.py",
    "test_optim.py",
    "test_force_families.py",
    "test_solve.py",
    "test_fast_fixed.py",
)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONG_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONG_MODULES)))
