"""The message side: view message types and adapters (message <-> view vectors), CDR templates and padding, raw
CDR views, and the message-class lookup + ROS environment set-up (``ros_env``)."""
