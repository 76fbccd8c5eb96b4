"""Dynamic identification from recordings: the regressor (regressor), the base parameters (base)."""
