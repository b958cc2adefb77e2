"""The parameter screen: PX4 parameter metadata (the vehicle's, or the table), values and edits."""
