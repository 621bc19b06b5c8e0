"""Per-arm module of Hsu's decentralized law (44), and independent resolved-acceleration mode (46)."""
