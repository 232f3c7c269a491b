"""The serialized FMU state: a format of our own that can carry data only (pure, no FMI).

A state is a mapping of names to values of a few kinds: numpy arrays of float64, int64 or bool
(written as their raw little-endian bytes with dtype and shape), tuples of floats (as float64
arrays), and str, int, float, bool or None scalars. `encode` writes it, `decode` reads it back with
`struct` and `np.frombuffer` alone: nothing in the bytes is executed, imported or looked up, and
anything but this layout raises `StateFormatError` naming what is wrong.

Layout (little-endian):

    magic        8 bytes  b"STWFMUS\\0"
    version      u16      FORMAT_VERSION
    reserved     u16      0
    guid         u32 length + UTF-8
    entry count  u32
    entries      u16 name length + UTF-8 name, u8 kind, then per kind:
                   float: f64; int: i64; bool: u8 (0 or 1); str: u32 length + UTF-8; none: nothing;
                   array, tuple: u8 dtype code, u8 ndim, ndim x u64 shape, the raw bytes
    checksum     u32      CRC-32 of every byte before it

Compatibility rule: a reader accepts exactly its own FORMAT_VERSION and its own FMU's GUID (the GUID
changes with every build whose variables or code change), so a state is read back only by the
build that wrote it; any other bytes are refused, never guessed at.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Mapping
from typing import Any

import numpy as np

MAGIC = b"STWFMUS\0"
FORMAT_VERSION = 1
#: dtype code -> numpy dtype: the only dtypes an array may have
DTYPES: dict[int, np.dtype] = {1: np.dtype("<f8"), 2: np.dtype("<i8"), 3: np.dtype("|b1")}
_CODES = {dtype: code for code, dtype in DTYPES.items()}
_KINDS = {"float": 1, "int": 2, "bool": 3, "str": 4, "none": 5, "array": 6, "tuple": 7}
_KIND_NAMES = {code: name for name, code in _KINDS.items()}
MAX_NDIM = 4
MAX_NAME = 256
_HEADER = struct.Struct("<8sHHI")
_INT64 = (-(2**63), 2**63 - 1)


class StateFormatError(ValueError):
    """The bytes are not a state this reader accepts (the message says why)."""


def kind_of(value: Any) -> str:
    """The kind a value is stored as; StateFormatError for a value of no kind."""
    if value is None:
        return "none"
    if isinstance(value, bool | np.bool_):
        return "bool"
    if isinstance(value, int | np.integer):
        return "int"
    if isinstance(value, float | np.floating):
        return "float"
    if isinstance(value, str):
        return "str"
    if isinstance(value, np.ndarray):
        if value.dtype not in _CODES and value.dtype.newbyteorder("<") not in _CODES:
            raise StateFormatError(f"arrays of dtype {value.dtype} cannot be stored")
        return "array"
    if isinstance(value, tuple) and all(isinstance(x, float) for x in value):
        return "tuple"
    raise StateFormatError(f"a value of type {type(value).__name__} cannot be stored")


def _array_dtype(value: np.ndarray) -> np.dtype:
    for dtype in DTYPES.values():
        if value.dtype == dtype or value.dtype.newbyteorder("<") == dtype:
            return dtype
    raise StateFormatError(f"arrays of dtype {value.dtype} cannot be stored")


def encode(guid: str, entries: Mapping[str, Any]) -> bytes:
    """The bytes of the state `entries` of the FMU `guid`."""
    out = bytearray()
    guid_bytes = guid.encode("utf-8")
    out += _HEADER.pack(MAGIC, FORMAT_VERSION, 0, len(guid_bytes)) + guid_bytes
    out += struct.pack("<I", len(entries))
    for name, value in entries.items():
        name_bytes = name.encode("utf-8")
        if not 0 < len(name_bytes) <= MAX_NAME:
            raise StateFormatError(f"entry name {name!r}: 1 to {MAX_NAME} bytes")
        kind = kind_of(value)
        out += struct.pack("<H", len(name_bytes)) + name_bytes + struct.pack("<B", _KINDS[kind])
        if kind == "float":
            out += struct.pack("<d", float(value))
        elif kind == "int":
            if not _INT64[0] <= int(value) <= _INT64[1]:
                raise StateFormatError(f"entry {name}: integer {value} does not fit 64 bits")
            out += struct.pack("<q", int(value))
        elif kind == "bool":
            out += struct.pack("<B", 1 if value else 0)
        elif kind == "str":
            text = value.encode("utf-8")
            out += struct.pack("<I", len(text)) + text
        elif kind in ("array", "tuple"):
            array = np.asarray(value, dtype="<f8") if kind == "tuple" else value
            dtype = _array_dtype(array)
            if array.ndim > MAX_NDIM:
                raise StateFormatError(f"entry {name}: {array.ndim} dimensions (at most {MAX_NDIM})")
            out += struct.pack("<BB", _CODES[dtype], array.ndim)
            out += struct.pack(f"<{array.ndim}Q", *array.shape)
            out += np.ascontiguousarray(array, dtype=dtype).tobytes()
    out += struct.pack("<I", zlib.crc32(out))
    return bytes(out)


class _Reader:
    """Bounds-checked reads from the payload."""

    def __init__(self, data: bytes) -> None:
        self.data, self.pos = data, 0

    def take(self, n: int, what: str) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise StateFormatError(f"truncated: {what} needs {n} bytes at offset {self.pos}, "
                                   f"{len(self.data) - self.pos} left")
        chunk = self.data[self.pos:self.pos + n]
        self.pos += n
        return chunk

    def unpack(self, fmt: str, what: str) -> tuple:
        return struct.unpack(fmt, self.take(struct.calcsize(fmt), what))

    def text(self, n: int, what: str) -> str:
        try:
            return self.take(n, what).decode("utf-8")
        except UnicodeDecodeError:
            raise StateFormatError(f"{what} is not UTF-8") from None


def decode(data: bytes, guid: str) -> dict[str, Any]:
    """The entries of the state in `data`, which must be one written by `encode` for `guid` in this
    FORMAT_VERSION. Arrays come back as new writable arrays, tuples as tuples of floats."""
    data = bytes(data)
    if len(data) < _HEADER.size + 8:
        raise StateFormatError(f"{len(data)} bytes: too short to be a serialized FMU state")
    magic, version, reserved, _ = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise StateFormatError("not a serialized FMU state of this library (wrong magic bytes)")
    if version != FORMAT_VERSION or reserved != 0:
        raise StateFormatError(f"state format version {version}; this FMU reads version {FORMAT_VERSION} "
                               "only")
    (checksum,) = struct.unpack_from("<I", data, len(data) - 4)
    if zlib.crc32(data[:-4]) != checksum:
        raise StateFormatError("checksum mismatch: the state bytes are damaged")
    reader = _Reader(data[:-4])
    reader.take(_HEADER.size - 4, "header")
    (guid_len,) = reader.unpack("<I", "GUID length")
    written_for = reader.text(guid_len, "GUID")
    if written_for != guid:
        raise StateFormatError(f"the state was written by the FMU {written_for!r}, not by this one "
                               f"({guid!r})")
    (count,) = reader.unpack("<I", "entry count")
    entries: dict[str, Any] = {}
    for _ in range(count):
        (name_len,) = reader.unpack("<H", "entry name length")
        if not 0 < name_len <= MAX_NAME:
            raise StateFormatError(f"entry name of {name_len} bytes")
        name = reader.text(name_len, "entry name")
        if name in entries:
            raise StateFormatError(f"entry {name} twice")
        (kind_code,) = reader.unpack("<B", f"kind of {name}")
        kind = _KIND_NAMES.get(kind_code)
        if kind is None:
            raise StateFormatError(f"entry {name}: unknown kind {kind_code}")
        entries[name] = _read_value(reader, name, kind)
    if reader.pos != len(reader.data):
        raise StateFormatError(f"{len(reader.data) - reader.pos} bytes after the last entry")
    return entries


def _read_value(reader: _Reader, name: str, kind: str) -> Any:
    if kind == "float":
        return reader.unpack("<d", name)[0]
    if kind == "int":
        return reader.unpack("<q", name)[0]
    if kind == "bool":
        (flag,) = reader.unpack("<B", name)
        if flag > 1:
            raise StateFormatError(f"entry {name}: boolean byte {flag}")
        return bool(flag)
    if kind == "str":
        (n,) = reader.unpack("<I", f"length of {name}")
        return reader.text(n, name)
    if kind == "none":
        return None
    code, ndim = reader.unpack("<BB", f"dtype of {name}")
    dtype = DTYPES.get(code)
    if dtype is None:
        raise StateFormatError(f"entry {name}: unknown dtype code {code}")
    if ndim > MAX_NDIM or (kind == "tuple" and (ndim != 1 or dtype != DTYPES[1])):
        raise StateFormatError(f"entry {name}: {ndim} dimensions of dtype {dtype} for a {kind}")
    shape = reader.unpack(f"<{ndim}Q", f"shape of {name}")
    count = math.prod(shape)
    if count > len(reader.data):  # cannot fit: refused before multiplying by the item size
        raise StateFormatError(f"entry {name}: shape {shape} is larger than the state")
    raw = reader.take(count * dtype.itemsize, name)
    if dtype == DTYPES[3] and raw.translate(None, b"\0\1"):
        raise StateFormatError(f"entry {name}: a boolean array holds bytes other than 0 and 1")
    array = np.frombuffer(raw, dtype=dtype).reshape(shape).astype(dtype.newbyteorder("="), copy=True)
    if kind == "tuple":
        return tuple(array.tolist())
    return array
