"""The per-process build cache, and the controllers and plant grids built through it: the
same compiled Functions, each user on its own buffers."""

from __future__ import annotations

import threading

import numpy as np

from uuv_casadi.memo import BuildCache
from uuv_casadi.simulation.mission_loop import plant_integrator
from uuv_casadi.simulation.registry import build_controller


def test_the_cache_keeps_the_most_recent_and_builds_each_key_once():
    built: list[str] = []

    def make(key):
        return lambda: built.append(key) or [key]

    cache: BuildCache[list[str]] = BuildCache(size=2)
    first = cache.get("a", make("a"))
    assert cache.get("a", make("a")) is first and built == ["a"]
    cache.get("b", make("b"))
    cache.get("a", make("a"))  # "a" is now the most recent: "b" goes first
    cache.get("c", make("c"))
    cache.get("a", make("a"))
    cache.get("b", make("b"))
    assert built == ["a", "b", "c", "b"]


def test_threads_that_miss_together_all_get_the_first_value_kept():
    cache: BuildCache[object] = BuildCache()
    barrier = threading.Barrier(4)
    got: list[object] = []

    def build():
        barrier.wait(timeout=5)  # all four miss before any stores
        return object()

    threads = [threading.Thread(target=lambda: got.append(cache.get("k", build))) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(got) == 4 and all(g is got[0] for g in got)


def test_controllers_share_compiled_functions_but_not_buffers(scenario):
    one, two = (build_controller(scenario, "qlpv_mpc") for _ in range(2))
    for phase in one.solvers:
        a, b = one.solvers[phase], two.solvers[phase]
        assert a.function is b.function and a is not b and a.caller is not b.caller
    first, second = plant_integrator(scenario), plant_integrator(scenario)
    x = np.zeros(first.plant.n_states)
    thrust = np.full(first.plant.n_thrusters, 50.0)
    a = first.advance_grid(x, thrust, thrust, np.zeros(3), 0.1, 2)
    b = second.advance_grid(x, thrust, thrust, np.zeros(3), 0.1, 2)
    steps = first.steps_per_output(0.1, 2)
    assert first._grid(steps, 2) is not second._grid(steps, 2)  # own buffers
    assert first._grid(steps, 2).function is second._grid(steps, 2).function
    np.testing.assert_array_equal(a, b)
