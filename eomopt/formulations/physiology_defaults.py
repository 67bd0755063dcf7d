"""Calibrated constants of the physiological formulations (docs/physiology.md).

:data:`TONIC_ACTIVATION` is one of the two calibrated parameters of eomopt's physiological
model: the tonic activation a_0 of ``physiological-tonic`` that makes the lateral rectus
pull :data:`TONIC_TARGET_N` at primary gaze on the bundled ``upat-physiological``
problem. A test re-fits it (:func:`eomopt.analysis.physiology.calibrate_tonic`) and
checks this value.
"""

#: Calibration target: LR tension at primary gaze (N), 12 g, the middle of the 10–14 g
#: that a parabola through Collins, O'Meara & Scott 1975's minimum and maximum gives at 0°.
TONIC_TARGET_N = 12.0 * 9.80665e-3
#: The fitted tonic activation a_0 (dimensionless).
TONIC_ACTIVATION = 0.07827
