"""Eye-in-hand unplug and plug-in (paper section 3.4, Table 5)."""
