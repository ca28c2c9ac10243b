"""rosbag2 bags of the topic contract: writing, reading, recording and playing them.

* :mod:`.bagio`: the contract's topics and types, and a lockstep tape or columns written as a bag;
* :mod:`.bagwriter`: the recorder's crash-safe writer, one committed segment every few tenths
  of a second;
* :mod:`.bagread`: any bag read back into columns (MCAP or sqlite3, complete or cut short);
  damage is reported, never misread;
* :mod:`.recorder_node`, :mod:`.player_node`: the rclpy recorder and player (``furuta bag``),
  with their command-line :mod:`.arguments`.

The CDR layouts of the messages are :mod:`furuta_ros_support.cdr`'s, shared with the loop nodes.
"""
