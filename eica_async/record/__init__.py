"""Recordings: writing, reading, replaying and comparing them."""
