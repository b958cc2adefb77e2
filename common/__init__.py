"""Ground-floor helpers any package may import (`gcs`, `sim_bridge`, `airframe`); imports only
the standard library and nothing of this project."""
