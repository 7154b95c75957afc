"""lockstep.warm, which a server calls at its start so that no student's run pays for loading
the compiled kernels: it runs both kernels (TD control and Monte Carlo ES) and says how long it
took."""

from __future__ import annotations

import time

import pytest

from rl_core.modelfree import lockstep

pytest.importorskip("numba")


def test_warm_loads_both_kernels_and_gives_its_own_seconds():
    from rl_core.modelfree import compiled

    start = time.perf_counter()
    seconds = lockstep.warm()
    elapsed = time.perf_counter() - start
    assert 0 < seconds <= elapsed  # measured from its own start, not from the clock's zero
    assert compiled.td_kernel.signatures and compiled.es_kernel.signatures
