"""What people watch the pendulum with: its URDF, /joint_states, and the Foxglove view.

Off the loop's path: these read the loop's topics at a display rate and publish nothing the loop
reads.
"""
