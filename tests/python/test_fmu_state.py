"""FMU state, independence and misuse, for both FMI versions (FMPy slaves; see test_fmu_util).

- get/set/serialise: a run continued from a serialised, deserialised and restored state
  reproduces the run continued after taking it, bit for bit, in the same instance and in a
  second one;
- two instances with different severities, stepped interleaved in one process, give exactly
  what each gives alone;
- misuse: doStep before initialisation, an unknown value reference, a parameter set after
  initialisation, a doStep at the wrong time, a NULL instance, a wrong GUID/token → error
  status (FMPy raises) and a log message; the instance keeps working afterwards.

On the uniform level-0 mesh (`mesh_level = 0`): these check the state and the API, not the
resolution; test_fmu_fmi.py runs the default graded mesh.
"""
import math

import pytest
from fmpy.fmi1 import FMICallException

from test_fmu_util import Slave

H = 0.005


def q_at(k):
    return 1e-6 * (1.0 + 0.5 * math.sin(0.7 * k))


def run(s, k0, n):
    out = []
    for k in range(k0, k0 + n):
        s.set(Q_in=q_at(k))
        s.step(k * H, H)
        out.append(s.get("P_in", "dP", "P_distal", "WSS_max", "FFR_running"))
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_state_round_trip_is_bit_for_bit(version, tmp_path):
    s = Slave(version, tmp_path)
    s.init(mesh_level=0)
    run(s, 0, 4)
    st = s.get_state()
    blob = s.serialize(st)
    s.free_state(st)
    a = run(s, 4, 4)
    st2 = s.deserialize(blob)
    s.set_state(st2)
    b = run(s, 4, 4)
    assert a == b  # Python float equality: bit for bit for finite values
    other = Slave(version, tmp_path, name="other")
    other.init(mesh_level=0)
    other.set_state(st2)
    assert run(other, 4, 4) == a
    s.free_state(st2)
    s.close()
    other.close()


@pytest.mark.parametrize("version", [2, 3])
def test_two_instances_stay_independent(version, tmp_path):
    alone = {}
    for sev in (0.4, 0.7):
        s = Slave(version, tmp_path, name=f"alone{sev}")
        s.init(severity=sev, mesh_level=0)
        alone[sev] = run(s, 0, 3)
        s.close()
    a = Slave(version, tmp_path, name="a")
    b = Slave(version, tmp_path, name="b")
    a.init(severity=0.4, mesh_level=0)
    b.init(severity=0.7, mesh_level=0)
    got = {0.4: [], 0.7: []}
    for k in range(3):
        got[0.4] += run(a, k, 1)
        got[0.7] += run(b, k, 1)
    assert got == alone
    assert got[0.7][-1][1] > got[0.4][-1][1]  # the tighter lesion drops more pressure
    a.close()
    b.close()


@pytest.mark.parametrize("version", [2, 3])
def test_misuse_gives_error_and_message(version, tmp_path):
    s = Slave(version, tmp_path)
    with pytest.raises(FMICallException):
        s.step(0.0, H)
    assert "not allowed" in s.messages[-1][1] and s.messages[-1][0] == 3
    s.init(mesh_level=0)
    with pytest.raises(FMICallException):
        s.fmu.getReal([999]) if version == 2 else s.fmu.getFloat64([999])
    assert "unknown value reference 999" in s.messages[-1][1]
    with pytest.raises(FMICallException):
        s.set(severity=0.6)
    assert "cannot be set" in s.messages[-1][1]
    with pytest.raises(FMICallException):
        s.step(1.0, H)
    assert "doStep at t = 1" in s.messages[-1][1]
    # the instance still works
    assert len(run(s, 0, 1)) == 1
    if version == 2:
        status = s.fmu.dll.fmi2DoStep(None, 0.0, H, 1)
    else:
        status = s.fmu.dll.fmi3DoStep(None, 0.0, H, True, None, None, None, None)
    assert status == 3  # a NULL instance: Error, no crash
    s.close()
    with pytest.raises(Exception):
        Slave(version, tmp_path, name="bad", guid="{00000000-0000-0000-0000-000000000000}")
