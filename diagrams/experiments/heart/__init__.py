"""Eye-to-hand heart tracking (paper section 3.3, Table 4)."""
