"""The MuJoCo engine: the MjSpec generator (:mod:`.model`) and its physics (:mod:`.physics`)."""
