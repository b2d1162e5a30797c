"""Official protocol: episodes, replay check, reports, plots and video."""
