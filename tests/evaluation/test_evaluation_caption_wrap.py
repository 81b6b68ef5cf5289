"""A figure's caption is broken into lines where matplotlib's own ``wrap=True`` breaks it.

`figures.wrapped` measures each caption once (decision 0177); the oracle is matplotlib
itself: the same figure drawn with ``wrap=True`` must give the same pixels.
"""

from __future__ import annotations

import io
import string

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.figure import Figure
from PIL import Image

from actors.evaluation.figures import wrapped

DPI = 60  # low, so that each example draws fast; the breaks are measured at this dpi


def _png(fig: Figure) -> np.ndarray:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return np.asarray(Image.open(io.BytesIO(buf.getvalue())))


def _drawn(text: str, width: float, x: float, size: float, ours: bool) -> np.ndarray:
    fig = Figure(figsize=(width, 1.2))
    if ours:
        fig.text(x, 0.05, wrapped(fig, text, x, size, dpi=DPI), ha="left", va="bottom",
                 fontsize=size, rotation_mode="anchor")
    else:
        fig.text(x, 0.05, text, ha="left", va="bottom", fontsize=size, wrap=True)
    return _png(fig)


def _same_as_matplotlib(text: str, width: float, x: float, size: float) -> bool:
    return bool(np.array_equal(_drawn(text, width, x, size, True),
                               _drawn(text, width, x, size, False)))


_words = st.text(alphabet=string.ascii_letters + string.digits + ".,;:'()±-", min_size=1,
                 max_size=14)


@settings(max_examples=25, deadline=None)
@given(st.lists(_words, min_size=1, max_size=40), st.floats(1.5, 10.0),
       st.sampled_from([0.0, 0.01, 0.3]), st.sampled_from([6.0, 7.0, 10.0]))
def test_caption_breaks_where_matplotlib_wraps(words: list[str], width: float, x: float,
                                               size: float) -> None:
    assert _same_as_matplotlib(" ".join(words), width, x, size)


def test_degenerate_captions_break_as_matplotlib_does() -> None:
    long_word = "x" * 200  # wider than the figure: a line of its own, as matplotlib does
    for text in ("", "one", f"a {long_word} b", "two\nparagraphs of some words",
                 "double  spaces  here", "Fig. 3's caption — with a dash ± and (0.05)"):
        assert _same_as_matplotlib(text, 3.0, 0.01, 7.0), text


def test_lines_fit_and_keep_every_word() -> None:
    fig = Figure(figsize=(4.0, 2.0))
    text = " ".join(f"word{i}" for i in range(60))
    lines = wrapped(fig, text, 0.01, 7.0, dpi=DPI).split("\n")
    assert len(lines) > 1
    assert " ".join(lines) == text
