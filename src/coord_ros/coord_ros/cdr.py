"""The control path's messages as serialized bytes (CDR), without rclpy message objects.

Receiving a message makes rclpy build a Python message object field by field;
publishing one converts it back. For the few standard messages every step sends
(sensor_msgs/JointState, std_msgs/Float64MultiArray) that conversion costs about as
much as DDS itself here (coord_bringup.bench_messages: 54 µs of CPU per message event
typed, 29 µs raw). So the nodes publish and take these as bytes (rclpy's
`publish(bytes)` and `create_subscription(..., raw=True)`) and encode and decode them
here with `struct`. The encoding is plain little-endian CDR (XCDR1, what
rmw_fastrtps_cpp writes): a 4-byte encapsulation header, then each field aligned to
its own size, counted from the end of that header. tests/test_cdr.py checks both
directions against rclpy's own serialization (field by field: rclpy leaves its
padding bytes uninitialized, so the bytes themselves differ there).
"""

from __future__ import annotations

import struct

import numpy as np

_HEADER = b"\x00\x01\x00\x00"  # CDR, little endian
_EMPTY = np.zeros(0)  # an empty array field, shared by the decoders' fast path (read-only)
_EMPTY.flags.writeable = False
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


class CdrError(ValueError):
    """Bytes that are not the expected message."""


def _pad(n: int, align: int) -> int:
    return (-n) % align


class _Writer:
    def __init__(self):
        self.parts: list[bytes] = [_HEADER]
        self.n = 0  # bytes of payload so far (alignment counts from here)

    def _put(self, b: bytes) -> None:
        self.parts.append(b)
        self.n += len(b)

    def align(self, a: int) -> None:
        p = _pad(self.n, a)
        if p:
            self._put(b"\x00" * p)

    def u32(self, v: int) -> None:
        self.align(4)
        self._put(_U32.pack(v))

    def stamp(self, ns: int) -> None:
        self.align(4)
        self._put(_STAMP.pack(*divmod(int(ns), 1_000_000_000)))

    def string(self, s: str) -> None:
        b = s.encode()
        self.u32(len(b) + 1)
        self._put(b + b"\x00")

    def strings(self, names) -> None:
        self.u32(len(names))
        for s in names:
            self.string(s)

    def doubles(self, values) -> None:
        a = np.ascontiguousarray(values, dtype="<f8")
        self.u32(a.size)
        if a.size:
            self.align(8)
            self._put(a.tobytes())

    def bytes(self) -> bytes:
        self.align(4)  # RTPS carries payloads in multiples of 4 bytes
        return b"".join(self.parts)


class _Reader:
    def __init__(self, data: bytes):
        if len(data) < 4 or data[:2] != b"\x00\x01":
            raise CdrError("not little-endian CDR")
        self.b = memoryview(data)[4:]
        self.i = 0

    def align(self, a: int) -> None:
        self.i += _pad(self.i, a)

    def u32(self) -> int:
        self.align(4)
        if self.i + 4 > len(self.b):
            raise CdrError("truncated")
        (v,) = _U32.unpack_from(self.b, self.i)
        self.i += 4
        return v

    def stamp(self) -> int:
        self.align(4)
        if self.i + 8 > len(self.b):
            raise CdrError("truncated")
        sec, nsec = _STAMP.unpack_from(self.b, self.i)
        self.i += 8
        return sec * 1_000_000_000 + nsec

    def string(self) -> str:
        n = self.u32()
        if n < 1 or self.i + n > len(self.b):
            raise CdrError("bad string")
        s = bytes(self.b[self.i : self.i + n - 1]).decode()
        self.i += n
        return s

    def strings(self) -> list[str]:
        n = self.u32()
        if n > len(self.b):
            raise CdrError("bad sequence length")
        return [self.string() for _ in range(n)]

    def doubles(self) -> np.ndarray:
        n = self.u32()
        if not n:
            return np.zeros(0)
        self.align(8)
        end = self.i + 8 * n
        if end > len(self.b):
            raise CdrError("truncated")
        a = np.frombuffer(self.b, dtype="<f8", count=n, offset=self.i).astype(float)
        self.i = end
        return a


# ---------------------------------------------------------------- sensor_msgs/JointState
def encode_joint_state(
    stamp_ns: int,
    frame_id: str,
    names,
    position=(),
    velocity=(),
    effort=(),
) -> bytes:
    w = _Writer()
    w.stamp(stamp_ns)
    w.string(frame_id)
    w.strings(names)
    w.doubles(position)
    w.doubles(velocity)
    w.doubles(effort)
    return w.bytes()


def decode_joint_state(data: bytes) -> tuple[int, str, list[str], np.ndarray, np.ndarray, np.ndarray]:
    """(stamp_ns, frame_id, names, position, velocity, effort); CdrError on bad bytes."""
    try:
        r = _Reader(data)
        return r.stamp(), r.string(), r.strings(), r.doubles(), r.doubles(), r.doubles()
    except (UnicodeDecodeError, struct.error) as exc:
        raise CdrError(str(exc)) from None


class JointStateEncoder:
    """JointStates whose frame, names and array lengths stay fixed (the control path
    sends the same layout every step): the constant middle is encoded once, and each
    message is one struct.pack of the stamp and the values."""

    def __init__(self, frame_id: str, names, n_position: int, n_velocity: int = 0, n_effort: int = 0):
        w = _Writer()
        w.stamp(0)
        w.string(frame_id)
        w.strings(list(names))
        self._middle = b"".join(w.parts)[12:]  # frame and names, after encapsulation and stamp
        fmt, n = "<", w.n
        for count in (n_position, n_velocity, n_effort):
            pad = _pad(n, 4)
            fmt += "x" * pad + "I"
            n += pad + 4
            if count:
                pad = _pad(n, 8)
                fmt += "x" * pad + f"{count}d"
                n += pad + 8 * count
        fmt += "x" * _pad(n, 4)
        self._tail = struct.Struct(fmt)
        self._counts = (n_position, n_velocity, n_effort)

    def encode(self, stamp_ns: int, position=(), velocity=(), effort=()) -> bytes:
        values = []
        for count, v in zip(self._counts, (position, velocity, effort)):
            values.append(count)
            if count:
                values.extend(v.tolist() if isinstance(v, np.ndarray) else v)  # floats, not numpy scalars
        stamp = _STAMP.pack(*divmod(int(stamp_ns), 1_000_000_000))
        return b"".join((_HEADER, stamp, self._middle, self._tail.pack(*values)))


class JointStateDecoder:
    """Decodes the JointStates of one publisher: the first message of a layout is read
    field by field, and later ones with the same frame, names and lengths are read at
    the offsets found then (one comparison and one unpack)."""

    def __init__(self):
        self._key: bytes | None = None
        self.checked: list[str] | None = None  # the names of the layout a caller has checked (same_layout)

    def same_layout(self, names) -> bool:
        """Whether `names` (of a message just decoded) is the layout last marked
        `checked`: a message read at the learnt offsets has its frame and names
        byte for byte, and returns the very list of them."""
        return names is not None and names is self.checked

    def decode(self, data: bytes) -> tuple[int, str, list[str], np.ndarray, np.ndarray, np.ndarray]:
        """(stamp_ns, frame_id, names, position, velocity, effort); CdrError on bad bytes."""
        key = self._key
        if key is not None and len(data) == self._size and data[12 : 12 + len(key)] == key:
            sec, nsec = _STAMP.unpack_from(data, 4)
            vals = self._tail.unpack_from(data, 12 + len(key))
            (a0, b0), (a1, b1), (a2, b2) = self._slices
            if vals[a0 - 1] == b0 - a0 and vals[a1 - 1] == b1 - a1 and vals[a2 - 1] == b2 - a2:
                return (
                    sec * 1_000_000_000 + nsec,
                    self._frame,
                    self._names,
                    np.array(vals[a0:b0]) if b0 > a0 else _EMPTY,
                    np.array(vals[a1:b1]) if b1 > a1 else _EMPTY,
                    np.array(vals[a2:b2]) if b2 > a2 else _EMPTY,
                )
        out = decode_joint_state(data)
        self._learn(data, out)
        return out

    def _learn(self, data: bytes, out) -> None:
        _, frame, names, p, v, e = out
        w = _Writer()
        w.stamp(0)
        w.string(frame)
        w.strings(names)
        start = w.n  # payload offset of the arrays' part
        fmt, n, slices, i = "<", start, [], 0
        for arr in (p, v, e):
            pad = _pad(n, 4)
            fmt += "x" * pad + "I"
            n += pad + 4
            i += 1
            if arr.size:
                pad = _pad(n, 8)
                fmt += "x" * pad + f"{arr.size}d"
                n += pad + 8 * arr.size
            slices.append((i, i + arr.size))
            i += arr.size
        self._key = bytes(data[12 : 4 + start])
        self._tail = struct.Struct(fmt)
        self._slices = slices
        self._size = len(data) if len(data) >= 4 + n else -1
        self._frame, self._names = frame, names
        # the counts read at the learnt offsets must be those of this layout
        vals = self._tail.unpack_from(data, 4 + start)
        if any(vals[a - 1] != b - a for a, b in slices):
            self._key = None


# ---------------------------------------------------- stamped messages of fixed strings and doubles
class StampedDoublesEncoder:
    """A message laid out as a header (stamp, frame_id), more fixed strings, then only
    float64 fields (no sequences): geometry_msgs/WrenchStamped (6 doubles after the
    frame), nav_msgs/Odometry (child_frame_id, then pose, its covariance, twist and its
    covariance: 85 doubles). The strings are encoded once; each message is one
    struct.pack of the stamp and the doubles. The bridge records its truth with these
    (rclpy's serialization of a message object: 9-16 µs here, plus filling it)."""

    def __init__(self, frame_id: str, n_doubles: int, *strings: str):
        w = _Writer()
        w.stamp(0)
        w.string(frame_id)
        for x in strings:
            w.string(x)
        self._middle = b"".join(w.parts)[12:]  # the strings, after encapsulation and stamp
        n = w.n
        pad = _pad(n, 8) if n_doubles else 0
        self._tail = struct.Struct("<" + "x" * pad + f"{n_doubles}d" + "x" * _pad(n + pad + 8 * n_doubles, 4))

    def encode(self, stamp_ns: int, values) -> bytes:
        stamp = _STAMP.pack(*divmod(int(stamp_ns), 1_000_000_000))
        return b"".join((_HEADER, stamp, self._middle, self._tail.pack(*values)))


def wrench_stamped_encoder(frame_id: str) -> StampedDoublesEncoder:
    """geometry_msgs/WrenchStamped: values are force x y z, torque x y z."""
    return StampedDoublesEncoder(frame_id, 6)


ODOMETRY_COVARIANCE = (0.0,) * 36


def odometry_encoder(frame_id: str, child_frame_id: str) -> StampedDoublesEncoder:
    """nav_msgs/Odometry: values are position (3), orientation x y z w, pose covariance
    (36), linear (3) and angular (3) velocity, twist covariance (36)."""
    return StampedDoublesEncoder(frame_id, 85, child_frame_id)


# ---------------------------------------------------------------- rosgraph_msgs/Clock
def encode_clock(ns: int) -> bytes:
    """A rosgraph_msgs/Clock at `ns` (builtin_interfaces/Time: int32 sec, uint32 nanosec)."""
    return _HEADER + _STAMP.pack(*divmod(int(ns), 1_000_000_000))


# ---------------------------------------------------------------- std_msgs/Float64MultiArray
def encode_float64_array(data) -> bytes:
    """A Float64MultiArray with an empty layout, as a forward_command_controller takes it."""
    w = _Writer()
    w.u32(0)  # layout.dim: empty
    w.u32(0)  # layout.data_offset
    w.doubles(data)
    return w.bytes()


class Float64ArrayEncoder:
    """encode_float64_array's bytes for arrays of a fixed length: one struct.pack."""

    def __init__(self, n: int):
        # payload: dim count 0, data_offset 0, data count n, then (aligned to 8) the doubles
        self._struct = struct.Struct(f"<III{_pad(12, 8) if n else 0}x{n}d")
        self._n = n

    def encode(self, data) -> bytes:
        if len(data) != self._n:
            return encode_float64_array(data)
        return _HEADER + self._struct.pack(0, 0, self._n, *data)


class Float64ArrayDecoder:
    """decode_float64_array, with a fast path for the layout a forward_command_controller
    is sent (an empty layout, one array of the expected length): its values are read
    straight off the bytes; anything else is read field by field."""

    def __init__(self, n: int):
        self._n = n
        self._prefix = _HEADER + _U32.pack(0) + _U32.pack(0) + _U32.pack(n)
        self._offset = len(self._prefix) + (_pad(12, 8) if n else 0)
        self._size = self._offset + 8 * n

    def decode(self, data: bytes) -> np.ndarray:
        if len(data) == self._size and data[: len(self._prefix)] == self._prefix:
            return np.frombuffer(data, dtype="<f8", count=self._n, offset=self._offset).astype(float)
        return decode_float64_array(data)


def decode_float64_array(data: bytes) -> np.ndarray:
    """The data of a Float64MultiArray (its layout is read past); CdrError on bad bytes."""
    try:
        r = _Reader(data)
        for _ in range(r.u32()):  # MultiArrayDimension: label, size, stride
            r.string()
            r.u32()
            r.u32()
        r.u32()  # data_offset
        return r.doubles()
    except (UnicodeDecodeError, struct.error) as exc:
        raise CdrError(str(exc)) from None
