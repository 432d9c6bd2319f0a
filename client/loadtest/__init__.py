"""`pdq-loadtest`: K paced clients against N robots with closed accounting."""
