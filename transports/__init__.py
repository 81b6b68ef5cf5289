"""Transports implementing ``eica_async.Transport``: in-process (the default) and zenoh.

Each registers under ``eica.transports`` in pyproject.toml; its entry point's name is the
config's ``transport.kind`` and ``[transport.KIND]`` its settings table.
"""


import importlib as _importlib
import typing as _typing

if _typing.TYPE_CHECKING:
    from .inproc import InProcTransport

__all__ = ["InProcTransport"]


def __getattr__(name: str) -> _typing.Any:
    # On first use (PEP 562): `eica router` imports transports.zenoh.router, which needs
    # neither the codec nor the messages (nor numpy) that the in-process transport does.
    if name != "InProcTransport":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = _importlib.import_module(".inproc", __name__).InProcTransport
    globals()[name] = value
    return value
