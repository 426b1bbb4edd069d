"""Localizers (interfaces.Localizer): the particle filter, the EKF and the baselines, with their models.

:mod:`.particle_filter` (the paper's), :mod:`.kalman` (``ekf``), :mod:`.baselines` (``truth``, ``odometry``,
``noisy``, ``noisy_white``); the models they share: :mod:`.motion`, :mod:`.sensor_models`, :mod:`.raycast`;
and :mod:`.scan_match`, the scan-to-map registration the map updates and the robust controller use.
"""
