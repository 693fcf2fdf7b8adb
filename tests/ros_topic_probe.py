#!/usr/bin/python3
"""Subscribes to the ROS bridge's topics and prints every message, one line each.

It decodes the raw bytes itself (rospy.AnyMsg), so that it checks the wire layout UVDAR's
nodes expect rather than trusting the bridge's own generated code; the type and md5sum come
from the connection header. Floats are printed with repr (they read back exactly).

  blinkers <topic> <type> <md5> <sec> <nsec> <height> <width> <n> (<x> <y> <value>)*n
  framerate <topic> <type> <md5> <value>
  bearings <topic> <type> <md5> <sec> <nsec> <frame_id> <body_frame_id> <camera_id>
           <trigger_seq> <gap_before> <n> (<track> <signal> <target> <confidence> <x> <y>
           <bcx> <bcy> <bcz> <bbx> <bby> <bbz> <peak> <predicted> <age>)*n
  poses <topic> <type> <md5> <sec> <nsec> <frame_id> <n> (<id> <px> <py> <pz> <qx> <qy> <qz> <qw>
           <covariance, 36 numbers row-major>)*n
  messages <topic> <type> <md5> <pl_carrying> <uav_id> <heading> <msg_type> <n> <payload>*n

Usage: ros_topic_probe.py [--blinkers T] [--framerate T] [--bearings T] [--poses T] [--messages T]
(each topic given is subscribed to)
"""
import argparse
import struct
import sys

import rospy


def emit(words):
    sys.stdout.write(" ".join(str(w) for w in words) + "\n")
    sys.stdout.flush()


class Reader:
    def __init__(self, buf):
        self.buf = buf
        self.pos = 0

    def take(self, fmt):
        values = struct.unpack_from("<" + fmt, self.buf, self.pos)
        self.pos += struct.calcsize("<" + fmt)
        return values

    def string(self):
        (n,) = self.take("I")
        s = self.buf[self.pos:self.pos + n].decode()
        self.pos += n
        return s

    def done(self):
        if self.pos != len(self.buf):
            raise ValueError("%d bytes left over" % (len(self.buf) - self.pos))


def header(msg, kind, topic):
    c = msg._connection_header
    return [kind, topic, c["type"], c["md5sum"]]


def on_blinkers(msg, topic):
    r = Reader(msg._buff)
    sec, nsec, height, width, n = r.take("IIIII")
    words = header(msg, "blinkers", topic) + [sec, nsec, height, width, n]
    for _ in range(n):
        words += [repr(v) for v in r.take("ddd")]
    r.done()
    emit(words)


def on_framerate(msg, topic):
    r = Reader(msg._buff)
    (value,) = r.take("f")
    r.done()
    emit(header(msg, "framerate", topic) + [repr(value)])


def on_bearings(msg, topic):
    r = Reader(msg._buff)
    _seq, sec, nsec = r.take("III")
    frame_id = r.string()
    body_frame_id = r.string()
    camera_id, trigger_seq, gap, n = r.take("HQBI")
    words = header(msg, "bearings", topic) + [sec, nsec, frame_id, body_frame_id, camera_id, trigger_seq, gap, n]
    for _ in range(n):
        words += [repr(v) if isinstance(v, float) else v for v in r.take("IhhfffddddddHBI")]
    r.done()
    emit(words)


def on_poses(msg, topic):
    # mrs_msgs/PoseWithCovarianceArrayStamped: Header, then PoseWithCovarianceIdentified[]
    # (uint64 id, geometry_msgs/Pose as 7 float64, float64[36] covariance).
    r = Reader(msg._buff)
    _seq, sec, nsec = r.take("III")
    frame_id = r.string()
    (n,) = r.take("I")
    words = header(msg, "poses", topic) + [sec, nsec, frame_id, n]
    for _ in range(n):
        (pose_id,) = r.take("Q")
        words += [pose_id] + [repr(v) for v in r.take("7d")] + [repr(v) for v in r.take("36d")]
    r.done()
    emit(words)


def on_messages(msg, topic):
    # uvdar_core/RecMsg: bool pl_carrying, int32 uav_id, float32 heading, int32 msg_type,
    # float32[] payload (no header).
    r = Reader(msg._buff)
    pl_carrying, uav_id, heading, msg_type, n = r.take("BifiI")
    words = header(msg, "messages", topic) + [pl_carrying, uav_id, repr(heading), msg_type, n]
    words += [repr(v) for v in r.take("%df" % n)]
    r.done()
    emit(words)


def main():
    ap = argparse.ArgumentParser()
    callbacks = {"blinkers": on_blinkers, "framerate": on_framerate, "bearings": on_bearings, "poses": on_poses,
                 "messages": on_messages}
    for kind in callbacks:
        ap.add_argument("--" + kind)
    args = ap.parse_args()
    rospy.init_node("uvdar_ros_bridge_probe", anonymous=True)
    for kind, callback in callbacks.items():
        topic = getattr(args, kind)
        if topic:
            rospy.Subscriber(topic, rospy.AnyMsg, callback, callback_args=topic)
    emit(["subscribed"])
    rospy.spin()


if __name__ == "__main__":
    main()
