"""``f2c launch``: the launch plan and process supervision (``plan``), the episode monitor and the run plot."""
