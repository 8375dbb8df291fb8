"""The virtual operator: task scripts streaming TCP pose targets with human-like noise."""
