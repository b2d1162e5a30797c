"""The official protocol: episodes, replay check, reports, metrics and statistics."""
