"""SUMO traffic grid bridge (paper section 5.2, appendix D.2): the gymnasium env (:mod:`.env`)."""
