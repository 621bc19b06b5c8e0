"""Coordinator of Hsu's decentralized multi-arm law (40)-(43): object tracking, load distribution, internal force."""
