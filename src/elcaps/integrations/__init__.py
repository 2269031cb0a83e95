"""Adapters that plug elcaps into other libraries (each imports its library only when imported)."""
