"""Accuracy tests run in float64.

Compiled programs are shared between the tests, the pytest-xdist workers and the subprocesses the
CLI and notebook tests start, through JAX's persistent compilation cache in `.jax_cache_tests/`
(keyed by the program text, the jax version and the backend, so a stale entry is never reused for
a different program). Set JAX_COMPILATION_CACHE_DIR to put it elsewhere. XLA's expensive LLVM
passes and its constant folding are off in the tests: they buy run-time speed, and the tests
check results, not speed."""

import os
import pathlib

os.environ.setdefault("JAX_COMPILATION_CACHE_DIR",
                      str(pathlib.Path(__file__).resolve().parent.parent / ".jax_cache_tests"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

# The expensive LLVM passes cost compile time, which dominates these small cases (measured on a
# 1.2k-particle gradient test: 58 s instead of 75 s of compilation, run time not longer).
# Constant folding: many tests close over a case's arrays and neighbour list, which XLA then
# embeds as constants and folds at compile time (arrays of thousands of rows; "Constant folding
# an instruction is taking > 1s"). Without the folding the whole suite, run cold on the 2-core
# CPU, took 13 min 52 s against 21 min 56 s with it (pytest, 227 and 226 tests, 2026-12-21,
# hours apart on a machine whose speed varies); back to back, the V-gradient test compiled its
# two programs in 39 s and 18 s against 57 s and 26 s. The subprocesses (CLI, notebooks)
# inherit the flags.
for _flag in ("--xla_llvm_disable_expensive_passes=true",
              "--xla_disable_hlo_passes=constant_folding"):
    if _flag.split("=")[0] not in os.environ.get("XLA_FLAGS", ""):
        os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " " + _flag).strip()

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
