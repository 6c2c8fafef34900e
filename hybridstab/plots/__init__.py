"""Figures, one module each: basin maps (``basin``), trajectories (``trajectory``), the normal
form's phase portrait (``phase``); ``output`` writes them."""
