"""Python classes of ROS 2 message types, by name.

Does what ``rosidl_runtime_py.utilities.get_message`` does (that package is not among the
Jazzy wheels this project installs).
"""

from __future__ import annotations

import importlib
from functools import cache

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.msgdefs import normalize_type


@cache
def message_class(type_name: str) -> type:
    """The generated class of ``pkg/msg/Name`` (``pkg/Name`` accepted); raises BagError."""
    pkg, namespace, name = normalize_type(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{namespace}"), name)
    except (ImportError, AttributeError):
        missing = f"{pkg}.{namespace}.{name}"
        raise BagError(f"message type {type_name} is not installed ({missing})") from None
