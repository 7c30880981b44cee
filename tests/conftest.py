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
- XLA compiles the tests' programs with its elemental fusion emitters at LLVM optimisation level 1
  (``--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=1``): the suite's
  programs are many, small and short-lived, and about four fifths of its time was making them.
  Measured on a 2-core machine, whole suite with 2 workers (651 tests), three runs within 35
  minutes: 412 s (12.7 CPU-minutes) with these, 489 s (15.1) with the default MLIR fusion
  emitters at level 0, 656 s (19.7) with the default compilation (it shared the machine with a
  74 s test run). (The machine's load moves such
  runs by a third between hours: the level-0 run took 748 s an hour earlier.) Results
  differ from a user's default compilation by round-off only, as they did at level 0 (a fixed-step
  and an adaptive run of a floating-sun stage: equal to the last bit; their gradients 2.6e-16 and
  5.3e-16 relative; an adaptive run of the two-speed clutch train 4.9e-15; level 0 with the fusion
  emitters: 1.9e-15, 6.3e-15, 1.6e-15, 3.8e-14, 1.3e-15). Tests assert against tolerances far
  above that, and must pass with ``GEARJAX_TEST_XLA_OPT=default`` (compile as a user's program
  is compiled) too. XLA aborts on a flag it does not know, so the flags are first tried in a
  subprocess; where this jaxlib lacks them the suite falls back to level 0 alone, then to the
  default. Flags already in ``XLA_FLAGS`` are left alone.
- The elemental emitters at level 0 are not used, although faster still: there, the
  reverse-mode gradient of an adaptive run (test_solve.py's forward-vs-reverse check) is off by
  1.45e-6 relative and scatters by 1.7e-6 under 1e-13 changes of its input. With a checkpoint at
  every step (``RecursiveCheckpointAdjoint(checkpoints=max_steps)``, nothing recomputed) it is
  exact, so at that level the backward pass's recomputed steps differ from the forward pass's;
  levels 1 and 2 agree with forward mode to 1e-14.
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
import subprocess
import sys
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

# the tests' compile flags, fastest first (module docstring)
TEST_XLA_FLAGS = (
    "--xla_cpu_use_fusion_emitters=false --xla_backend_optimization_level=1",
    "--xla_backend_optimization_level=0",
)
_FLAGS_ENV = "GEARJAX_TEST_XLA_FLAGS"  # the choice, made once and inherited by the xdist workers


def _supported_test_flags(base: str) -> str:
    """The first of TEST_XLA_FLAGS that this jaxlib accepts (XLA aborts on an unknown flag, so each
    is tried in a subprocess that compiles one small program), or "" if none."""
    probe = "import jax.numpy as jnp; (jnp.ones(3) @ jnp.ones(3)).block_until_ready()"
    for flags in TEST_XLA_FLAGS:
        env = dict(os.environ, XLA_FLAGS=(base + " " + flags).strip(), JAX_PLATFORMS="cpu")
        try:
            ok = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, timeout=300).returncode == 0
        except subprocess.TimeoutExpired:
            ok = False
        if ok:
            return flags
    return ""


# before JAX starts its CPU backend (it reads XLA_FLAGS then); xdist workers import this file too
_base_flags = os.environ.get("XLA_FLAGS", "")
if (os.environ.get("GEARJAX_TEST_XLA_OPT", "0") != "default"
        and not any(f in _base_flags for f in ("xla_backend_optimization_level", "xla_cpu_use_fusion_emitters"))):
    if _FLAGS_ENV not in os.environ:
        os.environ[_FLAGS_ENV] = _supported_test_flags(_base_flags)
    if os.environ[_FLAGS_ENV]:
        os.environ["XLA_FLAGS"] = (_base_flags + " " + os.environ[_FLAGS_ENV]).strip()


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
