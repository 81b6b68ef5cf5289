"""A pyserial port whose other end is our simulated servo line, for real Protocol 2.0 clients.

``SimSerial`` is a ``serial.SerialBase``: what a client writes goes to a
``SimulatedServoLine`` (byte stream, any chunking), the servos' status packets come
back in the input buffer. Line time is virtual: each write advances it by the
transfer time of its bytes at the port's baud rate, and ``advance(seconds)`` lets
the servos move. It never sleeps and never reads a clock.

Ways in:

- ``SimSerial.for_line(line)`` wraps a servo line you built;
- the URL ``eicasim://robovie2?config=PATH&seed=N`` builds one from a config,
  through pyserial's URL handlers (``serial.serial_for_url``) once
  ``"actors.robovie"`` is in ``serial.protocol_handler_packages`` (see
  ``url_handler_package``; the module is ``actors/robovie/protocol_eicasim.py``);
- ``sdk_port_handler(url)``: a ROBOTIS ``dynamixel_sdk.PortHandler`` that opens
  such a URL (the SDK's own ``setupPort`` only takes device names).
"""

from __future__ import annotations

import urllib.parse
from typing import Any

import numpy as np
from serial import SerialBase, SerialException

from .faults import Dice
from .model import DEFAULT_CONFIG, RobovieModel
from .servo import ServoBank, servo_params
from .servoline import SimulatedServoLine

url_handler_package = "actors.robovie"  # append to serial.protocol_handler_packages


def build_servo_line(model: RobovieModel, seed: int = 0) -> SimulatedServoLine:
    """A fault-free simulated servo line for ``model`` (the servos at joint zero)."""
    bank = ServoBank([servo_params(j, 0.0, model.servo_line.return_delay_s) for j in model.joints],
                     model.servo_line.cycle_s)
    return SimulatedServoLine(bank, model.servo_line.cycle_s,
                              dice=Dice(np.random.default_rng(seed)))


class SimSerial(SerialBase):  # type: ignore[misc]
    """pyserial port onto a ``SimulatedServoLine``."""

    BAUDRATES = (9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000)
    is_open: bool

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.line: SimulatedServoLine | None = None
        self.t = 0.0  # virtual line time, seconds
        self._in = bytearray()
        super().__init__(*args, **kwargs)

    @classmethod
    def for_line(cls, line: SimulatedServoLine, baudrate: int = 1000000) -> SimSerial:
        port = cls(None, baudrate=baudrate)
        port.line = line
        port.is_open = True
        return port

    def open(self) -> None:
        if self.is_open:
            raise SerialException("port already open")
        if self.line is None:
            self.line = self._line_from_url(str(self.port))
        self.is_open = True

    def _line_from_url(self, url: str) -> SimulatedServoLine:
        parts = urllib.parse.urlsplit(url)
        if parts.scheme != "eicasim":
            raise SerialException(f"expected eicasim://..., got {url!r}")
        opts = urllib.parse.parse_qs(parts.query)
        unknown = set(opts) - {"config", "seed"}
        if unknown:
            raise SerialException(f"unknown option(s) {sorted(unknown)} in {url!r}")
        config = opts.get("config", [str(DEFAULT_CONFIG)])[0]
        try:
            seed = int(opts.get("seed", ["0"])[0])
        except ValueError as e:
            raise SerialException(f"seed must be an integer in {url!r}") from e
        return build_servo_line(RobovieModel.load(config), seed)

    def close(self) -> None:
        self.is_open = False

    def _reconfigure_port(self, *args: Any, **kwargs: Any) -> None:
        pass  # nothing to configure; the baud rate only sets the virtual transfer time

    @property
    def in_waiting(self) -> int:
        return len(self._in)

    def read(self, size: int = 1) -> bytes:
        # Answers are produced during write(), so there is never anything to wait for.
        out = bytes(self._in[:size])
        del self._in[:size]
        return out

    def write(self, data: bytes | bytearray | list[int]) -> int:
        if self.line is None or not self.is_open:
            raise SerialException("port not open")
        payload = bytes(data)
        start = self.t
        self.t += len(payload) * 10.0 / self.baudrate
        for reply in self.line.receive(payload, self.t, start):
            self.t = max(self.t, reply.start) + len(reply.data) * 10.0 / self.baudrate
            self._in += reply.data
        return len(payload)

    def flush(self) -> None:
        pass

    def reset_input_buffer(self) -> None:
        self._in.clear()

    def reset_output_buffer(self) -> None:
        pass

    def advance(self, seconds: float) -> None:
        """Let ``seconds`` of virtual time pass on the servo line (the servos move)."""
        if self.line is None:
            raise SerialException("port not open")
        self.t += seconds
        self.line.advance_to(self.t)


def sdk_port_handler(url: str) -> Any:
    """A ``dynamixel_sdk.PortHandler`` that opens ``url`` with ``serial.serial_for_url``.

    Needs the optional ``dynamixel-sdk`` package and the URL handler registered
    (``serial.protocol_handler_packages``) for ``eicasim://`` URLs.
    """
    import serial
    from dynamixel_sdk import PortHandler

    class UrlPortHandler(PortHandler):  # type: ignore[misc]
        is_open: bool

        # Same as the SDK's setupPort, but through serial_for_url instead of serial.Serial.
        def setupPort(self, cflag_baud: int) -> bool:  # the SDK's method name
            if self.is_open:
                self.closePort()
            self.ser = serial.serial_for_url(self.port_name, baudrate=self.baudrate, timeout=0)
            self.is_open = True
            self.ser.reset_input_buffer()
            self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
            return True

    return UrlPortHandler(url)
