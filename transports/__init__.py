"""Transports implementing ``eica_async._core.transport.Transport``: in-process and zenoh."""

from .inproc import InProcTransport

__all__ = ["InProcTransport"]
