"""The host side of the aiactl wire protocol (``aiactl/aia_link.h``) on pyserial.

A controller target (the PIL firmware under QEMU, a board on a USB serial port)
is stepped sample by sample: :meth:`Link.reset` starts its controller,
:meth:`Link.step` sends the reference and the measurement of one sample and
returns the target's output, :meth:`Link.stop` closes the valves.  Frames are
encoded and decoded by the C core's own functions (``aia_link_encode``,
``aia_link_decode``), the ones the firmware runs.

Every failure of the link raises :class:`LinkError`, whose ``kind`` says what
happened: ``"frame"`` (a frame refused by either side: CRC, COBS, length,
version), ``"lost"`` / ``"repeated"`` (a sample number skipped or sent again),
``"timeout"`` (no answer within the link's timeout), ``"port"`` (the port
could not be opened or went away), ``"target"`` (the target refused the
configuration or sent what was not expected).

Examples
--------
>>> from aiactl.link import encode, decode, Message, SAMPLE
>>> frame = encode(Message(SAMPLE, 0, 7, (65536, -131072)))
>>> len(frame), frame[-1]
(19, 0)
>>> decode(frame[:-1]).values
(65536, -131072)
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from ._core import load
from .errors import AiactlError

__all__ = ["LinkError", "Message", "Hello", "Output", "Link", "encode", "decode", "real_to_wire", "wire_to_real",
           "RESET", "SAMPLE", "STOP", "DRIVE", "HELLO", "OUTPUT", "ERROR", "STOPPED", "FMT_Q16", "FMT_F32",
           "TARGETS", "bytes_per_sample"]

RESET, SAMPLE, STOP, DRIVE = 0x01, 0x02, 0x03, 0x04
HELLO, OUTPUT, ERROR, STOPPED = 0x81, 0x82, 0x83, 0x84
FMT_Q16, FMT_F32 = 0, 1
#: OUTPUT's code for DRIVE when v3 is the target's encoder position
CODE_ENCODER = 1
#: HELLO's target code -> name
TARGETS = {0: "board", 3: "m3", 4: "m4f", 10: "m0"}
#: ERROR's code -> LinkError kind
_TARGET_ERRORS = {1: "frame", 2: "lost", 3: "repeated", 4: "timeout", 5: "target", 6: "target"}
_TARGET_ERROR_TEXT = {1: "a frame it received was refused", 2: "a sample number was skipped",
                      3: "a sample number came again", 4: "no sample within its watchdog time",
                      5: "a sample without a successful reset", 6: "a message it does not take"}
#: seconds the answer to a reset may take at least (a target that is still booting)
RESET_TIMEOUT = 10.0
_FRAME_CAP = 64  # >= AIA_LINK_MAX_FRAME of aia_link.h
_DECODE_TEXT = {-1: "not a valid COBS encoding", -2: "wrong length", -3: "CRC mismatch",
                -4: "another protocol version", -5: "unknown message type", -6: "bad argument"}


class LinkError(AiactlError):
    """A failure of the link to a target; ``kind`` is one of frame, lost, repeated, timeout, port, target."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass(frozen=True)
class Message:
    """One message: type, code, sample number and its int32 values."""

    type: int
    code: int
    seq: int
    values: tuple[int, ...] = ()


@dataclass(frozen=True)
class Hello:
    """The target's answer to a reset."""

    fmt: int
    status: int
    dt: float
    target: str
    kp: float
    ki: float
    calib_ticks: int


@dataclass(frozen=True)
class Output:
    """The target's answer to one sample."""

    seq: int
    u: float
    u_raw: int
    inlet: int
    exhaust: int
    flags: int
    kp: float
    ki: float
    ticks: int
    #: DRIVE only: the position the target's own encoder reads (mm), None without an encoder
    position: float | None = None


def _lib() -> Any:
    return load("double")


def encode(msg: Message) -> bytes:
    """The frame of a message on the wire (COBS payload and the closing 0x00), by ``aia_link_encode``."""
    core = _lib()
    ffi, lib = core.ffi, core.lib
    m = ffi.new("aia_link_msg *")
    m.type, m.code, m.seq = msg.type, msg.code, msg.seq & 0xFFFFFFFF
    n = lib.aia_link_nvalues(msg.type)
    if n < 0 or len(msg.values) != n:
        raise ValueError(f"message type 0x{msg.type:02x} takes {n} values, got {len(msg.values)}")
    for i, v in enumerate(msg.values):
        m.v[i] = int(v)
    buf = ffi.new("uint8_t[]", _FRAME_CAP)
    size = lib.aia_link_encode(m, buf, _FRAME_CAP)
    if size == 0:
        raise ValueError(f"cannot encode {msg}")
    return bytes(ffi.buffer(buf, size))


def decode(frame: bytes) -> Message:
    """Decode one frame (without its 0x00) by ``aia_link_decode``; :class:`LinkError` (kind frame) if refused."""
    core = _lib()
    ffi, lib = core.ffi, core.lib
    m = ffi.new("aia_link_msg *")
    st = lib.aia_link_decode(frame, len(frame), m)
    if st != 0:
        raise LinkError("frame", f"a frame from the target was refused: {_DECODE_TEXT.get(st, st)} "
                                 f"({len(frame)} bytes: {frame[:40].hex()})")
    n = lib.aia_link_nvalues(m.type)
    return Message(m.type, m.code, m.seq, tuple(int(m.v[i]) for i in range(n)))


def bytes_per_sample() -> tuple[int, int]:
    """Bytes on the wire of one sample: (SAMPLE towards the target, OUTPUT back)."""
    return len(encode(Message(SAMPLE, 0, 0, (0, 0)))), len(encode(Message(OUTPUT, 0, 0, (0,) * 6)))


def real_to_wire(x: float, fmt: int) -> int:
    """A real value as the int32 of the wire: Q16.16 (``aia_fx_from_real``) or the bits of a float."""
    if fmt == FMT_Q16:
        return int(_lib().lib.aia_fx_from_real(x))
    return struct.unpack("<i", struct.pack("<f", x))[0]


def wire_to_real(v: int, fmt: int) -> float:
    """The int32 of the wire as a real value (``aia_fx_to_real`` or the float's value)."""
    if fmt == FMT_Q16:
        return float(_lib().lib.aia_fx_to_real(v))
    return struct.unpack("<f", struct.pack("<i", v))[0]


class Link:
    """A target on a serial port (a pyserial URL or device: ``/dev/ttyACM0``, ``/dev/pts/3``, ``socket://...``).

    Parameters
    ----------
    port : str or serial.Serial
        The device, or an open pyserial port.
    baudrate : int
        Line speed (921,600 carries 1 kHz both ways; ignored by a pty).
    timeout : float
        Seconds to wait for each answer before :class:`LinkError` (kind timeout).
    """

    def __init__(self, port: Any, *, baudrate: int = 921600, timeout: float = 1.0) -> None:
        try:
            import serial
        except ImportError as exc:  # pragma: no cover - the extra is part of the lock
            raise AiactlError("the link needs pyserial: pip install 'aiactl[serial]'") from exc
        self._serial_mod = serial
        self.timeout = float(timeout)
        self.name = port if isinstance(port, str) else getattr(port, "port", "?")
        try:
            self.port = serial.serial_for_url(port, baudrate=baudrate, timeout=0.05) if isinstance(port, str) \
                else port
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError("port", f"cannot open the serial port {port}: {exc}") from exc
        self._buf = bytearray()
        self.fmt = FMT_F32
        self.sent_bytes = 0
        self.received_bytes = 0
        #: test hook: called with each outgoing frame, returns the bytes actually written (fault injection)
        self.tx_filter: Callable[[Message, bytes], bytes] | None = None
        #: test hook: called with each frame received, returns False to drop it (fault injection)
        self.rx_filter: Callable[[bytes], bool] | None = None

    # -- raw frames
    def send(self, msg: Message) -> None:
        """Write one message."""
        frame = encode(msg)
        if self.tx_filter is not None:
            frame = self.tx_filter(msg, frame)
        try:
            self.port.write(frame)
        except (self._serial_mod.SerialException, OSError, ValueError, TypeError) as exc:
            raise LinkError("port", f"the serial port {self.name} went away while writing: {exc}") from exc
        self.sent_bytes += len(frame)

    def receive(self, timeout: float | None = None) -> Message:
        """The next message from the target (frames refused by the codec raise kind frame)."""
        deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
        while True:
            cut = self._buf.find(0)
            while cut >= 0:
                frame = bytes(self._buf[:cut])
                del self._buf[:cut + 1]
                if frame and (self.rx_filter is None or self.rx_filter(frame)):
                    return decode(frame)
                cut = self._buf.find(0)
            if time.monotonic() > deadline:
                raise LinkError("timeout", f"no answer from the target on {self.name} within "
                                           f"{self.timeout if timeout is None else timeout:g} s")
            try:
                chunk = self.port.read(max(1, self.port.in_waiting or 1))
            except (self._serial_mod.SerialException, OSError, ValueError, TypeError) as exc:
                raise LinkError("port", f"the serial port {self.name} went away while reading: {exc}") from exc
            if chunk:
                self.received_bytes += len(chunk)
                self._buf += chunk

    def _expect(self, msg_type: int, seq: int | None, what: str, timeout: float | None = None) -> Message:
        m = self.receive(timeout)
        if m.type == ERROR:
            kind = _TARGET_ERRORS.get(m.code, "target")
            raise LinkError(kind, f"the target stopped safe (valves closed) at {what}: "
                                  f"{_TARGET_ERROR_TEXT.get(m.code, f'error {m.code}')} "
                                  f"(last sample stepped {m.values[0]}, detail {m.values[1]})")
        if m.type != msg_type or (seq is not None and m.seq != seq):
            raise LinkError("target", f"expected message 0x{msg_type:02x} for {what}, got 0x{m.type:02x} "
                                      f"sample {m.seq}")
        return m

    # -- the protocol
    def reset(self, u_initial: float = 0.0) -> Hello:
        """Initialise the target's controller (bumpless from u_initial); its HELLO."""
        self._buf.clear()
        try:
            self.port.reset_input_buffer()
        except Exception:  # noqa: BLE001 - not every port has it
            pass
        # u_initial goes as a float's bits (a fixed-point target refuses any u_initial != 0)
        self.send(Message(RESET, 0, 0, (real_to_wire(u_initial, FMT_F32) if u_initial else 0,)))
        # the first answer may wait for the target to boot: at least RESET_TIMEOUT
        m = self._expect(HELLO, None, "the reset", max(self.timeout, RESET_TIMEOUT))
        self.fmt = m.code
        h = Hello(m.code, m.values[0], m.values[1] * 1e-6, TARGETS.get(m.values[2], str(m.values[2])),
                  wire_to_real(m.values[3], m.code), wire_to_real(m.values[4], m.code), m.values[5])
        if h.status != 0:
            raise LinkError("target", f"the target refused the controller (status {h.status}: "
                                      f"{_lib().message(h.status)})")
        return h

    def step(self, seq: int, r: float, y: float) -> Output:
        """One sample: send r and y, return the target's output for it."""
        self.send(Message(SAMPLE, 0, seq, (real_to_wire(r, self.fmt), real_to_wire(y, self.fmt))))
        return self._output(self._expect(OUTPUT, seq, f"sample {seq}"))

    def drive(self, seq: int, u: float) -> Output:
        """One open-loop sample: the target drives its valves with u."""
        self.send(Message(DRIVE, 0, seq, (real_to_wire(u, self.fmt),)))
        return self._output(self._expect(OUTPUT, seq, f"sample {seq}"))

    def _output(self, m: Message) -> Output:
        v = m.values
        duty = v[1] & 0xFFFFFFFF
        if m.code & CODE_ENCODER:  # DRIVE's answer from a target with an encoder: v3 is its position
            return Output(m.seq, wire_to_real(v[0], self.fmt), v[0], duty >> 16, duty & 0xFFFF, v[2], math.nan,
                          math.nan, v[5] & 0xFFFFFFFF, wire_to_real(v[3], FMT_Q16))
        return Output(m.seq, wire_to_real(v[0], self.fmt), v[0], duty >> 16, duty & 0xFFFF, v[2],
                      wire_to_real(v[3], self.fmt), wire_to_real(v[4], self.fmt), v[5] & 0xFFFFFFFF)

    def stop(self, timeout: float | None = None) -> tuple[int, int] | None:
        """Safe stop (valves closed): (deepest stack bytes, most ticks of a step), None if no answer."""
        try:
            self._buf.clear()
            self.send(Message(STOP, 0, 0, ()))
            deadline = time.monotonic() + (self.timeout if timeout is None else timeout)
            while time.monotonic() < deadline:
                m = self.receive(max(0.0, deadline - time.monotonic()))
                if m.type == STOPPED:
                    return m.values[0], m.values[1] & 0xFFFFFFFF
        except LinkError:
            return None
        return None

    def close(self) -> None:
        """Close the port."""
        try:
            self.port.close()
        except Exception:  # noqa: BLE001 - closing a port that went away
            pass

    def __enter__(self) -> "Link":
        return self

    def __exit__(self, *exc: Sequence[Any]) -> None:
        self.close()
