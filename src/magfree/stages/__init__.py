"""The method's stages, in the order data flows: ``fusion`` (6D orientation of each sensor,
VQF) → ``axes`` (the joint axes from the motion, with its ``axes_*`` parts) → ``hinge`` (the
constraint of two axes: frames, measurement z, eq. 1, joint angle; kernels in ``constraint``,
``joint``) → ``heading`` (δ(t), offline and causal, on ``heading_filter``); the two-axis joint
beside them (``two_axis``, ``heading_two_axis`` with its start search ``heading_two_axis_start``
and window filter ``heading_two_axis_filter``); private helpers start with ``_``.
"""
