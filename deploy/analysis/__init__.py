"""Offline analysis of what runs left behind: the audit and the language metrics."""
