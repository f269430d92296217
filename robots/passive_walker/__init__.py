"""passive_walker."""
