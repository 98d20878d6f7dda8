"""The stages put together: ``track`` (``track()``, a whole recording offline; ``causal``
with ``causal=True``), ``online`` (``HingeTracker``, sample by sample or in chunks, with
``online_axes``, ``online_two_axis`` and ``continuity``), ``notes`` (its warnings) and
``results`` (``TrackResult``, ``StreamChunk``).
"""
