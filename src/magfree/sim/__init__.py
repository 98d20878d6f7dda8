"""Simulated recordings with a known truth, for the tests and the demo: ``config``
(``SimConfig``) → ``motion`` → ``sensors`` → ``recording`` (``Recording``), put together by
``simulate`` (``simulate_hinge``).
"""
