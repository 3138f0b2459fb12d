"""``tethernet run``: simulate one scenario from the command line."""
