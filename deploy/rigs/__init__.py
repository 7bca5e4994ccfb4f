"""Rigs for running a troupe across a network: namespaces, partitions, credentials."""
