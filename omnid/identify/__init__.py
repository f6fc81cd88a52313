"""``omnid identify``: fit the model's parameters to a robot's own CAN logs (and poses).

``logs`` reads candump -L / MCAP / pose CSV, ``pose_files`` pose topics of MCAP files and
ROS 2 bags, ``pose_clock`` puts poses on the CAN log's clock, ``decoded`` decodes a log with
the configured DBC protocol and ``cia402_log`` one of CiA 402 drives (``readers`` picks by the
configured drive), ``replay`` drives a batch of candidates through their node banks,
``residuals`` compares, ``keys`` names the fitted keys and their bounds, ``fit`` fits (scipy's
trust-region least squares), ``session`` ties them together, ``report`` writes
``fitted.toml``, ``report.md`` and figures; ``synthetic`` generates logs with omnid itself
(tests, benchmark). See docs/identify.md.
"""
