"""The zenoh transport: publish/subscribe, presence and QoS over eclipse-zenoh 1.x."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .settings import HandoffSizes, TlsSettings, ZenohSettings
    from .transport import ZENOH_QOS, ZenohTransport

__all__ = ["ZENOH_QOS", "HandoffSizes", "TlsSettings", "ZenohSettings", "ZenohTransport"]

# On first use (PEP 562): the router needs the settings, not the transport and its codec.
_WHERE = {"HandoffSizes": "settings", "TlsSettings": "settings", "ZenohSettings": "settings",
          "ZENOH_QOS": "transport", "ZenohTransport": "transport"}


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value
