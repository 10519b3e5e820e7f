"""rclpy side of the message-layout interop check (see ros_interop.rs beside it).

Subscribes bfp_interfaces/msg/ForceEstimate on /bfp_interop/force/estimate
and prints each as a JSON line; publishes sensor_msgs/msg/FluidPressure on
/bfp_interop/pipette/pressure every 50 ms. Stops after COUNT estimates and
PUBLISH_S seconds of publishing, or after TIMEOUT_S.

usage: python interop_peer.py [COUNT] [PUBLISH_S] [TIMEOUT_S]
"""
import json
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from bfp_interfaces.msg import ForceEstimate
from sensor_msgs.msg import FluidPressure


def main():
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    publish_s = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    timeout_s = float(sys.argv[3]) if len(sys.argv) > 3 else 20.0
    rclpy.init()
    node = rclpy.create_node("py_peer", namespace="/bfp_interop")
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    got = []
    t0 = time.monotonic()

    def on_estimate(m):
        got.append(m)
        print(json.dumps({
            "t_ms": (time.monotonic() - t0) * 1e3,
            "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec,
            "frame_id": m.header.frame_id, "deflection": m.deflection, "force": m.force,
            "contact_radius": m.contact_radius, "stiffness": m.stiffness, "tension": m.tension,
            "curvature_radius": m.curvature_radius, "projection_length": m.projection_length,
            "pressure": m.pressure, "tier": m.tier, "error_bound": m.error_bound,
            "force_error": m.force_error, "force_uncertainty": m.force_uncertainty,
            "valid": m.valid, "status": m.status, "message": m.message,
        }), flush=True)

    node.create_subscription(ForceEstimate, "force/estimate", on_estimate, qos)
    pub = node.create_publisher(FluidPressure, "pipette/pressure", qos)
    i = 0
    first_pub = None

    def tick():
        nonlocal i, first_pub
        m = FluidPressure()
        m.header.stamp.sec = 2000 + i
        m.header.stamp.nanosec = 11
        m.header.frame_id = "pipette"
        m.fluid_pressure = 1000.0 + i
        m.variance = 0.5 * i
        pub.publish(m)
        if first_pub is None:
            first_pub = time.monotonic()
        i += 1

    node.create_timer(0.05, tick)
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        if len(got) >= count and first_pub is not None and now - first_pub >= publish_s:
            break
        if now - t0 > timeout_s:
            break
    # Graph check: the Rust publisher's type name as rclpy sees it.
    types = dict(node.get_topic_names_and_types())
    print(json.dumps({"graph": types.get("/bfp_interop/force/estimate", [])}), flush=True)
    node.destroy_node()
    rclpy.shutdown()
    sys.exit(0 if len(got) >= count else 1)


if __name__ == "__main__":
    main()
