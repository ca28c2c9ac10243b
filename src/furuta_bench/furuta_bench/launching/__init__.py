"""Launch files without ros2launch: read the YAML launch format's subset, run its nodes.

* :mod:`.description`: a ``*.launch.yaml`` (and what it includes) with its arguments, read into
  node actions; unknown keys, actions, substitutions and arguments refused by name;
* :mod:`.supervisor`: each node its own process, output prefixed, exits reported, respawn and
  ``on_exit: shutdown`` as ``ros2 launch`` does them, stopped in reverse order on Ctrl-C.
"""
