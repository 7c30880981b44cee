"""Suite-wide pytest set-up.

- The modules with the longest tests (mostly solver compilations of gradient checks) are scheduled
  first, so that with ``pytest -n 2`` the two workers do not end on a long test each other waits
  for. Order within a module is kept (module fixtures are set up once).
- The pytest-xdist workers share one JAX persistent compilation cache, in a temporary directory
  made for the run and removed after it (about two thirds of the suite's time is XLA compilation,
  and many programs are otherwise compiled once per worker); ``GEARJAX_TEST_COMPILATION_CACHE=0``
  turns it off.
- Runs that hung at 0 % CPU in ``static_equilibrium`` (test_multistage.py) were not the cache:
  native stacks (gdb) showed every XLA intra-op pool thread blocked in jaxlib's batched-LU
  ``ParallelBatchMap``; the static solve now maps its time points one by one (see
  ``gearjax/static.py``), and a test still running after 5 minutes dumps its Python stacks.
- XLA compiles the tests' programs with LLVM's optimisation level 0
  (``--xla_backend_optimization_level=0``): the suite's compiled programs are small and short-lived,
  so optimising them costs more than it saves (the whole suite uses about a fifth less CPU time).
  The results differ from the default level only by round-off (measured: 3e-15 relative on fixed-
  step runs and gradients; an adaptive run of the clutch train 4e-9, through its step controller);
  tests assert against tolerances far above that, and must pass at both levels. Set
  ``GEARJAX_TEST_XLA_OPT=default`` to compile as a user's program is compiled.
- XLA's elemental fusion emitters (``--xla_cpu_use_fusion_emitters=false``) were measured and are
  not used. At level 0 they cut the suite from 773 s to 594 s here, but that combination is not
  round-off-equal to the default: the reverse-mode gradient of an adaptive run (test_solve.py's forward-vs-reverse
  check) moved by 1.4e-6 relative and scattered by 1e-6 under 1e-13 changes of its input, while
  the same program at level 0 alone, at the default level, or with the elemental emitters at
  level 1 gives a smooth derivative equal to forward mode to 1e-14. At level 1 they saved only 7 %
  of the suite's test time, and were slower on the gradient tests.
- Where the adaptive programs' size comes from (diffrax 0.7.2, the 3-planet stage of
  test_gradients.py): 2 200 of the 3 481 HLO ops of the forward ``_core_adaptive`` program, and
  2 200 of the 4 020 of its linearisation, are diffrax's integration loop computing t1 − 100 ulp as
  100 unrolled ``prevbefore`` calls on the traced end time. Changing it means patching a
  dependency's internals, so it is left to upstream; with the installed copy edited to one call
  for a measurement (and restored), the first adaptive call took 5.6 s instead of 6.7 s and its first gradient
  11.4 s instead of 13.1 s.
- Equinox's runtime checks put a host callback in every solver program, so JAX keeps those out of
  the shared persistent cache. ``EQX_ON_ERROR=nan`` removes the callbacks, but over four gradient
  modules the workers then had 17 cache hits instead of 18: the two workers rarely compile the same
  program, so the setting is not used.
"""

from __future__ import annotations

import os
import shutil
import tempfile

# longest first, from `make test`'s --durations report
LONG_MODULES = (
    "test_profile_shift_grad.py",
    "test_gradients.py",
    "test_integration_dynamics.py",
    "test_sweep.py",
    "test_floquet.py",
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

_CACHE_ENV = "GEARJAX_TEST_JAX_CACHE_DIR"

# the command line's persistent compilation cache (~/.cache/gearjax) stays out of the tests and of
# the subprocesses they start; an xdist run shares its own temporary cache (pytest_configure)
os.environ.setdefault("GEARJAX_CACHE_DIR", "off")

# before JAX starts its CPU backend (it reads XLA_FLAGS then); xdist workers import this file too
if os.environ.get("GEARJAX_TEST_XLA_OPT", "0") != "default" and "xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0").strip()


def pytest_configure(config):
    if os.environ.get("GEARJAX_TEST_COMPILATION_CACHE", "1") == "0":
        return
    if hasattr(config, "workerinput"):  # an xdist worker: the controller made the directory
        path = os.environ.get(_CACHE_ENV)
    elif config.pluginmanager.hasplugin("xdist") and config.getoption("numprocesses", None):
        path = tempfile.mkdtemp(prefix="gearjax-test-jax-cache-")
        os.environ[_CACHE_ENV] = path  # inherited by the workers, started after this hook
        config._gearjax_cache_dir = path
    else:
        path = None  # one process: JAX's in-memory cache already shares compilations
    if path:
        import jax

        jax.config.update("jax_compilation_cache_dir", path)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def pytest_unconfigure(config):
    path = getattr(config, "_gearjax_cache_dir", None)
    if path:
        shutil.rmtree(path, ignore_errors=True)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: i for i, name in enumerate(LONG_MODULES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(LONG_MODULES)))
