"""The command line and what it runs: ``cli`` (commands, parser; ``cli_options``,
``settings_file``) → ``runner`` (one recording: load, track, write), ``comparison``
(the method comparison of ``evaluate``) and ``batch`` → ``report``
(plots, ``figures``); ``live``, ``livecmd`` (streams, LSL); ``demo``.
"""
