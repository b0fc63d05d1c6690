"""SUMO traffic grid bridge (paper section 5.2, appendix D.2): the gymnasium env (:mod:`.env`) and its simulator
node for the ROS service (:mod:`.node`, ``f2c-sim-sumo``)."""
