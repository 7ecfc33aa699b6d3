"""The accuracy lab: ground truth from real mocap, an ARKit-like capture simulator,
metrics between motions, and a per-take report."""
