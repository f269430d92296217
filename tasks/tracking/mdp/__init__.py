"""Tracking task terms."""
