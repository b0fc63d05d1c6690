"""The ROS 2 node processes: sensor (f2c-sensor), belief node (f2c-belief), policy node (f2c-policy), and the
shared init/executor/spin helpers (``node_main``) and rate-limited logging they use."""
