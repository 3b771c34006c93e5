"""Remote spaces: variants along the user-study axes and scenes fitted to real clips."""
