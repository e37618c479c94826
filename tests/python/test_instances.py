"""Several instances in one process (canBeInstantiatedOnlyOncePerProcess="false") do not
share state: interleaved or on parallel threads, each gives what it gives alone."""
import threading

import numpy as np
import pytest

from conftest import E0, G0, OMEGA, Slave

H = 2.5e-4
N = 720  # 0.18 s: almost two revolutions of the start-up transient
ALL_REALS = list(range(24))
STIFFER = {"material.E": 2 * E0}


def alone(unzipdir, md, params):
    with Slave(unzipdir, md) as s:
        s.initialize(params, speed=OMEGA)
        return run(s)


def run(s, n=N):
    rows = []
    for _ in range(n):
        s.step(H, OMEGA * s.t, OMEGA)
        rows.append(s.fmu.getReal(ALL_REALS))
    return np.array(rows)


@pytest.fixture(scope="module")
def references(unzipdir, md):
    return {"default": alone(unzipdir, md, {}), "stiffer": alone(unzipdir, md, STIFFER)}


def test_the_two_parameter_sets_differ(references):
    """E x2 changes the response (measured: the rocker stress differs by up to 251 MPa),
    so the comparisons below can tell the instances apart."""
    diff = np.abs(references["default"][:, 5] - references["stiffer"][:, 5]).max()
    assert diff > 1e8


def test_two_instances_interleaved(unzipdir, md, references):
    with Slave(unzipdir, md) as a, Slave(unzipdir, md) as b:
        a.initialize({}, speed=OMEGA)
        b.initialize(STIFFER, speed=OMEGA)
        rows_a, rows_b = [], []
        for _ in range(N):
            a.step(H, OMEGA * a.t, OMEGA)
            rows_a.append(a.fmu.getReal(ALL_REALS))
            b.step(H, OMEGA * b.t, OMEGA)
            rows_b.append(b.fmu.getReal(ALL_REALS))
        assert a.get(["material.E"]) == [E0]
        assert b.get(["material.E", "material.G"]) == [2 * E0, G0]
    assert np.array_equal(np.array(rows_a), references["default"])
    assert np.array_equal(np.array(rows_b), references["stiffer"])


def test_interleaved_with_different_step_sizes_and_a_freed_neighbour(unzipdir, md, references):
    """One instance takes 1 step while the other takes 2 of half the size; a third is
    created and freed in between: none disturbs the others."""
    with Slave(unzipdir, md) as coarse, Slave(unzipdir, md) as fine:
        coarse.initialize({}, speed=OMEGA)
        fine.initialize({}, speed=OMEGA)
        rows = []
        for i in range(N // 2):
            coarse.step(2 * H, OMEGA * coarse.t, OMEGA)
            for _ in range(2):
                fine.step(H, OMEGA * fine.t, OMEGA)
            rows.append(fine.fmu.getReal(ALL_REALS))
            if i == 100:
                with Slave(unzipdir, md) as third:
                    third.initialize(STIFFER, speed=OMEGA)
                    run(third, 10)
    assert np.array_equal(np.array(rows), references["default"][1::2])


def test_instances_on_parallel_threads(unzipdir, md, references):
    """Six instances, three of each parameter set, stepped on six Python threads at once
    (ctypes releases the GIL during the FMI calls)."""
    results, errors = {}, []
    barrier = threading.Barrier(6)

    def worker(k):
        try:
            params = {} if k % 2 == 0 else STIFFER
            with Slave(unzipdir, md) as s:
                s.initialize(params, speed=OMEGA)
                barrier.wait(timeout=60)
                results[k] = run(s)
        except Exception as e:  # reported below
            errors.append(repr(e))

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors
    assert sorted(results) == list(range(6))
    for k, rows in results.items():
        expected = references["default" if k % 2 == 0 else "stiffer"]
        assert np.array_equal(rows, expected), k
