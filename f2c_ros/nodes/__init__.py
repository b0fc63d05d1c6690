"""The ROS 2 node processes: sensor (f2c-sensor), belief node (f2c-belief), policy node (f2c-policy), and the
node executables' shared entry point (``node_main``: ``--help``, build, spin, summary, on the ROS lifecycle of
:mod:`f2c_ros.runtime`) and the rate-limited logging they use."""
