"""Metaworld bridge (paper section 5.3, appendix D.3): the gymnasium env (:mod:`.env`), a Sawyer manipulation task
seen by three third-person cameras, registered as ``F2C/MetaworldCameras-v0``."""
