"""Small shared helpers: quaternion math (wxyz), config plumbing."""
