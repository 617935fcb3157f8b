"""Segmenters: cut demonstrations into movement primitives.

Every segmenter is one module behind :class:`lfdkit.segment.base.Segmenter`, registered by name;
:func:`get_segmenter` builds one from its name and keyword parameters.
"""

from lfdkit.segment.base import (
    Segmentation,
    Segmenter,
    get_segmenter,
    register_segmenter,
    segmenters,
)

__all__ = ["Segmentation", "Segmenter", "get_segmenter", "register_segmenter", "segmenters"]
