"""Hypothesis strategies shared by the fuzz tests: any JSON value (what a peer could send)."""

from __future__ import annotations

from hypothesis import strategies as st


def json_values(max_size: int = 4, max_leaves: int = 20) -> st.SearchStrategy[object]:
    scalars = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8)
    return st.recursive(
        scalars,
        lambda inner: (
            st.lists(inner, max_size=max_size)
            | st.dictionaries(st.text(max_size=8), inner, max_size=max_size)
        ),
        max_leaves=max_leaves,
    )
