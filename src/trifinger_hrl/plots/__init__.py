"""Everything drawn: the matplotlib figures and the episode video (``plots.figure``: the
one matplotlib set-up, the ``viz`` extra, imported only when a figure is drawn)."""
