"""(package exports are set below)."""
