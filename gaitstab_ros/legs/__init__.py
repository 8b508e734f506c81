"""Laser leg tracker (Chalvatzaki et al., RA-L 2018, as used in Sec. III-A of the ICRA 2019 paper).

Both legs' positions at laser height and the gait phase from one planar scan at a time, in ``base_link``:

- :mod:`~gaitstab_ros.legs.config`: the parameters (``PARAMS``, ``LegTrackerConfig``; ``config/leg_tracker.yaml``)
- :mod:`~gaitstab_ros.legs.detection`: scan -> cleaned points -> ROI -> segments -> leg candidates
- :mod:`~gaitstab_ros.legs.imm_pf`: two particle filters x four gait-phase modes, joint PDA, IMM
  (with :mod:`~gaitstab_ros.legs.motion`, :mod:`~gaitstab_ros.legs.pda`, :mod:`~gaitstab_ros.legs.imm`,
  :mod:`~gaitstab_ros.legs.resample`)
- :mod:`~gaitstab_ros.legs.tracker`: :class:`LegTracker`, track start / loss / reset, one call per scan
- :mod:`~gaitstab_ros.legs.estimate`: the tracker's output per scan (mirrors gaitstab_msgs/GaitState)
- :mod:`~gaitstab_ros.legs.static_map`: memory of static objects for a fixed laser
- :mod:`~gaitstab_ros.legs.scan_health`: the input's health for ``/diagnostics``

The tracker's tools (evaluation, metrics, benchmark, real recordings, synthetic scans, the nearest-neighbour
baseline) are in :mod:`gaitstab_ros.lab.legs`; the ``gaitstab evaluate legs`` / ``bench legs`` front-ends in
:mod:`gaitstab_ros.cli`. Nothing here imports them.
"""
