"""Campaigns: many variants of one mission, each a run (docs/campaigns.md)."""
