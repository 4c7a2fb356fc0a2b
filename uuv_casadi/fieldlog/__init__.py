"""Field data in and out: a run's log as MCAP in ROS 2 message types (`recorder`), and
`uuv-casadi replay`, which feeds a recorded log through the vehicle's software (`replay`)."""
