"""Pure analysis: statistics, spectra, comparison with a reference, under-keel clearance."""
