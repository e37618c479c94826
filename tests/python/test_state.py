"""fmi2GetFMUstate / SetFMUstate / Serialize / DeSerialize: restoring a state replays the
simulation bit for bit, in the same instance or another one, and brings back the
parameters the state was saved with; damaged blobs are rejected with fmi2Error and leave
the instance usable."""
import numpy as np
import pytest

from conftest import BETA0, E0, OMEGA, FMICallException, Slave

H = 2.5e-4
ALL_REALS = list(range(24))


def advance(s, n, h=H):
    rows = []
    for _ in range(n):
        s.step(h, OMEGA * s.t, OMEGA)
        rows.append(s.fmu.getReal(ALL_REALS) + s.fmu.getInteger([42]))
    return np.array(rows)


@pytest.fixture(scope="module")
def saved(unzipdir, md):
    """An instance 100 steps into the benchmark, its state, the serialized state, and the
    200 steps that followed it."""
    s = Slave(unzipdir, md)
    s.initialize(speed=OMEGA)
    advance(s, 100)
    t_saved = s.t
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    after = advance(s, 200)
    yield {"slave": s, "state": state, "blob": blob, "t": t_saved, "after": after}
    s.fmu.freeFMUstate(state)
    s.free()


def test_set_state_replays_bit_for_bit(saved):
    s = saved["slave"]
    s.fmu.setFMUstate(saved["state"])
    s.t = saved["t"]
    again = advance(s, 200)
    assert np.array_equal(again, saved["after"])
    assert np.abs(saved["after"][:, 5]).max() > 1e7  # the rocker is stressed: not trivial


def test_state_restores_the_time(saved):
    """The state carries the time: the next step must start where the state was taken."""
    s = saved["slave"]
    s.fmu.setFMUstate(saved["state"])
    s.t = saved["t"] + 200 * H  # where the instance was before restoring
    with pytest.raises(FMICallException):
        s.fmu.doStep(s.t, H)
    assert any("is not the time of the instance" in m for m in s.error_messages())
    # recover by restoring the state again (allowed after fmi2Error)
    s.fmu.setFMUstate(saved["state"])
    s.t = saved["t"]
    assert np.array_equal(advance(s, 10), saved["after"][:10])


def test_serialized_state(saved, unzipdir, md):
    """The blob starts with "KEDFMU" and names the GUID; it holds at least displacement,
    velocity and acceleration of every elastic dof (8 bytes each: 432 bytes for the 18-dof
    model; measured 976 to 992 bytes, depending on the FMU's version) and grows with the
    mesh."""
    blob = saved["blob"]
    assert blob.startswith(b"KEDFMU")
    assert saved["slave"].md.guid.encode() in blob
    assert len(blob) >= 3 * 8 * 18
    s = saved["slave"]
    assert s.fmu.serializeFMUstate(saved["state"]) == blob  # deterministic
    with Slave(unzipdir, md) as finer:
        finer.initialize({"mesh.elements_per_link": 2})
        state = finer.fmu.getFMUstate()
        assert len(finer.fmu.serializeFMUstate(state)) >= len(blob) + 3 * 8 * 18
        finer.fmu.freeFMUstate(state)


def test_deserialize_in_the_same_instance(saved):
    s = saved["slave"]
    state = s.fmu.deSerializeFMUstate(saved["blob"])
    try:
        s.fmu.setFMUstate(state)
        s.t = saved["t"]
        assert np.array_equal(advance(s, 200), saved["after"])
    finally:
        s.fmu.freeFMUstate(state)


@pytest.mark.parametrize("initialized", [True, False])
def test_deserialize_in_a_second_instance(unzipdir, md, saved, initialized):
    """A second instance (initialized, or just instantiated) continues from the blob exactly
    as the first did."""
    with Slave(unzipdir, md) as other:
        if initialized:
            other.initialize()
        state = other.fmu.deSerializeFMUstate(saved["blob"])
        other.fmu.setFMUstate(state)
        other.fmu.freeFMUstate(state)
        other.t = saved["t"]
        assert np.array_equal(advance(other, 200), saved["after"])


# Parameters of an instance other than the saving one's (the saving one has the seed set)
OTHER_PARAMETERS = {
    "material.E": 2 * E0,
    "damping.beta": 0.0,
    "mesh.elements_per_link": 2,
    "flywheel.inertia": 0.0,
    "solver.max_step": 5e-5,
    "model.level": 1,
}
SAVED_PARAMETERS = {
    "material.E": E0,
    "damping.beta": BETA0,
    "mesh.elements_per_link": 1,
    "flywheel.inertia": 0.08065,
    "solver.max_step": 1e-4,
    "model.level": 0,
}


def test_state_restores_the_parameters_it_was_saved_with(unzipdir, md, saved):
    """A state carries the parameters (mechanism, damping, settings): restored in an instance
    with other parameters (another mesh, so other dofs, too), it brings the saving
    instance's parameters back: getReal/getInteger/getBoolean return the saved values and
    the instance goes on exactly as the saving one did, bit for bit."""
    with Slave(unzipdir, md) as other:
        other.initialize(OTHER_PARAMETERS, speed=OMEGA)
        advance(other, 7)
        assert other.get(list(OTHER_PARAMETERS)) == list(OTHER_PARAMETERS.values())
        assert other.get(["mesh.dofs"]) == [36]
        state = other.fmu.deSerializeFMUstate(saved["blob"])
        other.fmu.setFMUstate(state)
        other.fmu.freeFMUstate(state)
        assert other.error_messages() == []
        assert other.get(list(SAVED_PARAMETERS)) == list(SAVED_PARAMETERS.values())
        assert other.get(["mesh.dofs"]) == [18]
        other.t = saved["t"]
        assert np.array_equal(advance(other, 200), saved["after"])


def test_state_restores_a_parameter_changed_after_saving(saved):
    """damping.beta (tunable) changed after the state was taken: restoring the state brings
    the saved value back, and with it the saved run, bit for bit."""
    s = saved["slave"]
    s.fmu.setFMUstate(saved["state"])
    s.t = saved["t"]
    s.set({"damping.beta": 5 * BETA0})
    changed = advance(s, 50)
    assert s.get(["damping.beta"]) == [5 * BETA0]
    # the change did change the run (measured: 6.6 MPa at the 50th step)
    assert np.abs(changed[:, 5] - saved["after"][:50, 5]).max() > 1e6
    s.fmu.setFMUstate(saved["state"])
    s.t = saved["t"]
    assert s.get(["damping.beta"]) == [BETA0]
    assert np.array_equal(advance(s, 200), saved["after"])


def damaged_blobs(blob):
    def flipped(i):
        b = bytearray(blob)
        b[i] ^= 0x5A
        return bytes(b)

    return [
        ("magic flipped", flipped(0), 'do not start with "KEDFMU"'),
        ("GUID byte flipped", flipped(20), "corrupted"),
        ("payload byte flipped", flipped(len(blob) // 2), "checksum does not match"),
        ("last byte flipped", flipped(len(blob) - 1), "checksum does not match"),
        ("truncated to half", blob[: len(blob) // 2], "truncated"),
        ("one byte short", blob[:-1], "truncated"),
        ("empty", b"", "truncated"),
        ("one byte extra", blob + b"\0", "corrupted"),
    ]


@pytest.mark.parametrize("index", range(8))
def test_damaged_serialized_state_is_rejected(unzipdir, md, saved, index):
    """fmi2DeSerializeFMUstate returns fmi2Error with a message saying what is wrong; the
    instance survives: its last outputs can be read, a good state restores it, it steps on,
    and it can be freed."""
    label, blob, reason = damaged_blobs(saved["blob"])[index]
    s = Slave(unzipdir, md)
    s.initialize(speed=OMEGA)
    advance(s, 5)
    with pytest.raises(FMICallException) as err:
        s.fmu.deSerializeFMUstate(blob)
    assert err.value.function == "fmi2DeSerializeFMUstate"
    assert err.value.status == 3
    messages = s.error_messages()
    assert len(messages) == 1, label
    assert messages[0].startswith("fmi2DeSerializeFMUstate: ")
    assert reason in messages[0], label
    assert len(s.fmu.getReal(ALL_REALS)) == 24
    good = s.fmu.deSerializeFMUstate(saved["blob"])
    s.fmu.setFMUstate(good)
    s.fmu.freeFMUstate(good)
    s.t = saved["t"]
    assert np.array_equal(advance(s, 20), saved["after"][:20])
    s.free()
