"""An example control-law plugin of the DPS suite: a saturated PD (docs/plugins.md)."""
