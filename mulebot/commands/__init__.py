"""Subcommands of the ``mulebot`` CLI that are not services."""
