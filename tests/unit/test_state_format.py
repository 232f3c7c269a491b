"""The serialized FMU state (fmus/common/state_format.py) and its checks against an instance."""

from __future__ import annotations

import contextlib
import os
import pickle
import struct
import zlib

import numpy as np
import pytest

from fmus.common import state_format
from fmus.common.state_format import StateFormatError, decode, encode
from fmus.hydraulics.hydraulic_actuator_fmu import HydraulicActuator

GUID = "{1234-abcd}"
ENTRIES = {
    "reals": np.array([1.5, -0.0, np.nan, np.inf, 5e-324]),
    "ints": np.arange(6, dtype=np.int64).reshape(2, 3),
    "flags": np.array([True, False, True]),
    "pair": (0.1, 0.2),
    "x": 0.30000000000000004,
    "n": -(2**63),
    "b": True,
    "s": "pression p\u2081",
    "nothing": None,
}


def _resealed(data: bytes) -> bytes:
    """`data` with its checksum made right again (to reach the checks after it)."""
    return data[:-4] + struct.pack("<I", zlib.crc32(data[:-4]))


def test_every_kind_round_trips_bit_for_bit():
    back = decode(encode(GUID, ENTRIES), GUID)
    assert list(back) == list(ENTRIES)
    for name, value in ENTRIES.items():
        if isinstance(value, np.ndarray):
            assert back[name].dtype == value.dtype and back[name].shape == value.shape
            assert back[name].tobytes() == value.tobytes() and back[name].flags.writeable
        else:
            assert type(back[name]) is type(value) and (back[name] == value or value is None)


def test_the_layout_is_the_documented_one():
    data = encode(GUID, {"x": 2.0})
    assert data[:8] == b"STWFMUS\0" and struct.unpack_from("<HH", data, 8) == (state_format.FORMAT_VERSION, 0)
    guid_len = struct.unpack_from("<I", data, 12)[0]
    assert data[16:16 + guid_len].decode() == GUID
    assert struct.unpack_from("<I", data, 16 + guid_len)[0] == 1
    assert struct.unpack_from("<I", data, len(data) - 4)[0] == zlib.crc32(data[:-4])
    assert struct.unpack_from("<d", data, len(data) - 12)[0] == 2.0


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: b"XXXXXXXX" + d[8:], "wrong magic"),
        (lambda d: _resealed(d[:8] + struct.pack("<H", 2) + d[10:]), "version 2"),
        (lambda d: d[:-5] + bytes([d[-5] ^ 1]) + d[-4:], "checksum"),
        (lambda d: d[:40], "checksum"),
        (lambda d: _resealed(d[:-4] + b"\0" + d[-4:]), "after the last entry"),
        (lambda d: _resealed(d[:-60]), "truncated"),
        (lambda d: b"", "too short"),
    ],
)
def test_damaged_bytes_are_refused_with_the_reason(damage, message):
    with pytest.raises(StateFormatError, match=message):
        decode(damage(encode(GUID, ENTRIES)), GUID)


def test_a_state_of_another_fmu_is_refused():
    with pytest.raises(StateFormatError, match="written by the FMU"):
        decode(encode("{other}", ENTRIES), GUID)


def _one_entry(kind: int, body: bytes, name: bytes = b"v") -> bytes:
    guid = GUID.encode()
    payload = (b"STWFMUS\0" + struct.pack("<HHI", 1, 0, len(guid)) + guid + struct.pack("<I", 1)
               + struct.pack("<H", len(name)) + name + struct.pack("<B", kind) + body)
    return payload + struct.pack("<I", zlib.crc32(payload))


@pytest.mark.parametrize(
    ("kind", "body", "message"),
    [
        (99, b"", "unknown kind 99"),
        (6, struct.pack("<BB", 9, 1) + struct.pack("<Q", 1) + b"\0" * 8, "unknown dtype code 9"),
        (6, struct.pack("<BB", 1, 1) + struct.pack("<Q", 2**62), "larger than the state"),
        (6, struct.pack("<BB", 1, 9), "9 dimensions"),
        (6, struct.pack("<BB", 3, 1) + struct.pack("<Q", 2) + b"\1\7", "bytes other than 0 and 1"),
        (3, b"\2", "boolean byte 2"),
        (4, struct.pack("<I", 2) + b"\xff\xfe", "not UTF-8"),
        (7, struct.pack("<BB", 2, 1) + struct.pack("<Q", 1) + b"\0" * 8, "for a tuple"),
    ],
)
def test_an_entry_that_is_not_data_of_a_known_kind_is_refused(kind, body, message):
    with pytest.raises(StateFormatError, match=message):
        decode(_one_entry(kind, body), GUID)


def test_objects_cannot_be_written():
    with pytest.raises(StateFormatError, match="cannot be stored"):
        encode(GUID, {"f": object()})
    with pytest.raises(StateFormatError, match="dtype object"):
        encode(GUID, {"f": np.array([object()])})


class _Touch:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (os.system, (f"touch {self.path}",))


def test_a_pickle_is_refused_and_runs_nothing(tmp_path):
    canary = tmp_path / "canary"
    hostile = pickle.dumps({"values": _Touch(canary)})
    with pytest.raises(StateFormatError, match="wrong magic"):
        decode(hostile, GUID)
    slave = HydraulicActuator(instance_name="a", resources=".")
    with pytest.raises(StateFormatError):
        slave._fmu_state_from_bytes(hostile, GUID)
    assert not canary.exists()


# ------------------------------------------------------------------ against the instance
def _running() -> HydraulicActuator:
    slave = HydraulicActuator(instance_name="a", resources=".")
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.values["i"] = 0.01
    for k in range(3):
        slave.do_step(k * 1e-3, 1e-3)
    return slave


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda s: s.update(reals=s["reals"][:-1]), "entry reals"),
        (lambda s: s.update(reals=s["reals"].astype(np.float32)), "entry reals"),
        (lambda s: s.update({"values.valve_type": 1.0}), "values.valve_type: not a int"),
        (lambda s: s.update({"flags.dirty": 0}), "flags.dirty"),
        (lambda s: s.update({"model.state_values": (1.0, 2.0)}), "model.state_values: does not fit"),
        (lambda s: s.update({"model.stepper": 1.0}), "model.stepper: not an entry"),
        (lambda s: s.pop("values.init_mode"), "values.init_mode"),
    ],
)
def test_a_state_that_does_not_fit_the_instance_is_refused_and_changes_nothing(change, message):
    slave = _running()
    state = slave._get_fmu_state()
    change(state)
    before = slave._get_fmu_state()
    data = None
    with contextlib.suppress(StateFormatError):  # some changes make a state that cannot be written
        data = encode(GUID, state)
    with pytest.raises(ValueError, match=message):
        slave._set_fmu_state(state)
    if data is not None:
        with pytest.raises(ValueError, match=message):
            slave._fmu_state_from_bytes(data, GUID)
    after = slave._get_fmu_state()
    assert after.keys() == before.keys()
    assert all(np.array_equal(after[k], before[k], equal_nan=True) if isinstance(before[k], np.ndarray)
               else after[k] == before[k] for k in before)


def test_a_state_read_by_a_new_instance_continues_the_run_bit_for_bit():
    """A new instance (never set up, other parameters than the state's) takes the state's parameters,
    set-up objects and model state: the next steps equal the first instance's."""
    first = _running()
    data = first._fmu_state_to_bytes(first._get_fmu_state(), GUID)
    fresh = HydraulicActuator(instance_name="b", resources=".")
    fresh.values["A1"] = 2 * first.values["A1"]  # parameters differ until the state is set
    fresh._set_fmu_state(fresh._fmu_state_from_bytes(data, GUID))
    for k in range(3, 8):
        first.do_step(k * 1e-3, 1e-3)
        fresh.do_step(k * 1e-3, 1e-3)
        assert first.reals.tobytes() == fresh.reals.tobytes()
    assert first.state_values == fresh.state_values and fresh.values["A1"] == first.values["A1"]
