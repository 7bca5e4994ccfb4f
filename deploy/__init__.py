"""Everything around the processes: the command line, launching and supervision, network and
security rigs, watching, experiments and reports, offline analysis."""
