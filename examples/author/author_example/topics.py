"""The package's topics, declared once: each is a key, the message type it carries and
(through its category) its QoS. Components name their ports with these, never with
strings: a misspelt topic is an ImportError, a wrong message type a mypy error, and
``eica graph`` draws the wiring from them."""

from __future__ import annotations

from eica_async import Category, Sample, Topic, channel

from .messages import Reading

LEVEL = Topic(Category.SENSOR, "level", Reading, "the pretend sensor's readings, 100 Hz")
HEAD_STATE = Topic(Category.STATE, "head", Sample, "the pretend head's yaw and counters")
#: the head's command channel: {yaw} in rad
HEAD = channel("head", "the pretend head's yaw (rad)")
