"""Tracking against a truth: ``sync`` (the truth's time offset, from the data) and
``evaluate`` (errors, the heading-oracle floor, a Table-1-style summary).
"""
