"""Readers and writers of recording formats.

- :mod:`~magfree.io.table`: numeric CSV tables with a header (fast, NaN-preserving reading;
  fixed-decimal writing through :mod:`~magfree.io.csvformat`);
- :mod:`~magfree.io.columns`: column names, aliases and units written in headers;
- :mod:`~magfree.io.imu`: one sensor's signals from a CSV file, in SI units, checked
  (:mod:`~magfree.io.checks`);
- :mod:`~magfree.io.timebase`: two sensors on one time base;
- :mod:`~magfree.io.recording`: a recording as the command line names it (two files, one file
  with ``imu1_``/``imu2_`` columns, or DIODEM), loaded and aligned;
- :mod:`~magfree.io.truth`: ground truth ``q_S1_S2`` on the recording's time base;
- :mod:`~magfree.io.results`: the output file of ``magfree track``;
- :mod:`~magfree.io.diodem`: the DIODEM CSV format; :mod:`~magfree.io.exports` and
  :mod:`~magfree.io.opensense`: vendor exports and OpenSense files;
- :mod:`~magfree.io.stream`: CSV lines of a live stream; :mod:`~magfree.io.lsl` and
  :mod:`~magfree.io.lslpair`: Lab Streaming Layer in and out.
"""
