"""Is a ROS domain in use on this machine? `python -m coord_ros.domain busy ID` exits
0 when a DDS participant answers on domain ID within a short wait, 1 when none does.

scripts/bootstrap.sh picks each run's domain with it: the first ID from a per-process
start whose lock file it can hold (two of this project's runs never take the same
one) and on which no other participant answers (nor anyone else's)."""

from __future__ import annotations

import sys
import time

DOMAINS = range(1, 101)  # Fast DDS on localhost: each domain's ports stay clear of the others'


def participants_on(domain_id: int, wait_s: float = 1.0) -> list[str]:
    """Names of the ROS nodes seen on the domain within wait_s (this probe's own excluded)."""
    import rclpy

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    try:
        node = rclpy.create_node(f"coord_domain_probe_{domain_id}", context=ctx)
        end = time.monotonic() + wait_s
        names: list[str] = []
        while time.monotonic() < end:
            names = [n for n, _ in node.get_node_names_and_namespaces() if n != node.get_name()]
            if names:
                break
            time.sleep(0.02)
        node.destroy_node()
        return names
    finally:
        rclpy.shutdown(context=ctx)


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2 or args[0] != "busy" or not args[1].isdigit():
        print("usage: python -m coord_ros.domain busy DOMAIN_ID", file=sys.stderr)
        return 2
    names = participants_on(int(args[1]))
    if names:
        print(f"domain {args[1]} is in use by: {', '.join(sorted(set(names)))}", file=sys.stderr)
        return 0
    return 1


if __name__ == "__main__":
    sys.exit(main())
