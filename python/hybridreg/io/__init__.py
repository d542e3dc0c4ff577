"""Data in and out: pose files, device logs and their association, bags, exports, rotations."""
