"""The compiled kernels (the Rust crate in ``native/``, built as ``eica_async._native``):
the servo line's master and link, head kinematics, and the gaze kernels. Their Python
callers in ``actors/`` wrap them; this module is their public name."""

from ._native import *  # noqa: F403
