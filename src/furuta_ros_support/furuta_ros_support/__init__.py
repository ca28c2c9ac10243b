"""The ROS plumbing every furuta_ws node shares.

* :mod:`~furuta_ros_support.cdr`: the contract's messages in CDR, one layout per message, read
  and written one payload at a time (the loop nodes) or a whole topic at a time (the bags);
* :mod:`~furuta_ros_support.realtime`: SCHED_FIFO for a node's process, and its refusals;
* :mod:`~furuta_ros_support.ros_plumbing`: parameters (declared once, validated, swapped as one
  snapshot), publishers and raw subscriptions of the contract, and the executor loop (rclpy).

Only ``ros_plumbing`` imports rclpy; the cores of the other packages may use the other two.
"""
