"""Dual-track road profiles: ISO 8608 generation, golden-car IRI, spectra, file formats."""
