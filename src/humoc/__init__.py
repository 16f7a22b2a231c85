"""humoc: human motion optimal control."""
