"""Bags: the rosbag2 (MCAP) writer, the recorder node (f2c-record), the player (f2c-play) and bags -> training
data (``bag_dataset``)."""
