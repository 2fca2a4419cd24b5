"""What crosses a rig's boundary: recordings (Contract 1 of the rig's contracts, docs/rig.md)."""
