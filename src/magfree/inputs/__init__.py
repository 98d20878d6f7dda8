"""Input policy, before any stage: ``validate`` (arguments), ``plausibility`` (units, full
scale, dead sensors; ``stream_watch`` on a stream), ``dropouts`` (gaps bridged or cut) and
``quality`` (``MagfreeWarning``, every warning issued).
"""
