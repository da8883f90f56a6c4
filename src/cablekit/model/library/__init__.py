"""Built-in robot files (the CDSMG arrangements of the design reference, section 8)."""
