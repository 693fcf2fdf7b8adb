"""uvdar-listen's JSON line: keys and order, null for unknown IDs and non-finite numbers, and
the numbers formatted exactly as C's snprintf("%.*f") does (checked against the C library)."""

import ctypes
import ctypes.util
import json
import math
import random
import struct
import unittest

from uvdar import wire
from uvdar.json_lines import frame_report_json, json_number
from uvdar.wire import DroneRecord, FrameReport, FrameReportHeader, TargetRecord

_LIBC_NAME = ctypes.util.find_library("c")
_LIBC = ctypes.CDLL(_LIBC_NAME) if _LIBC_NAME else None


def c_format(value, decimals):
    buf = ctypes.create_string_buffer(512)
    _LIBC.snprintf(buf, len(buf), b"%.*f", ctypes.c_int(decimals), ctypes.c_double(value))
    return buf.value.decode()


def f32(bits):
    return struct.unpack("<f", struct.pack("<I", bits))[0]


class JsonNumberTest(unittest.TestCase):
    def test_non_finite_is_null(self):
        for v in (math.nan, -math.nan, math.inf, -math.inf, f32(0x7FC00001), f32(0xFF800000)):
            self.assertEqual(json_number(v, 3), "null")

    def test_known_spellings(self):
        self.assertEqual(json_number(-0.0, 3), "-0.000")
        self.assertEqual(json_number(-0.0001, 3), "-0.000")
        self.assertEqual(json_number(0.0625, 3), "0.062")  # an exact tie rounds to even
        self.assertEqual(json_number(f32(0x3F800000), 6), "1.000000")
        self.assertEqual(json_number(3.4028234663852886e38, 3), "340282346638528859811704183484516925440.000")

    @unittest.skipIf(_LIBC is None, "no C library to compare with")
    def test_same_as_the_c_library_for_random_floats(self):
        rng = random.Random(5)
        values = [f32(rng.getrandbits(32)) for _ in range(20000)]
        values += [rng.uniform(-2, 2) for _ in range(5000)]
        values += [f32(struct.unpack("<I", struct.pack("<f", rng.uniform(0, 1000)))[0]) for _ in range(5000)]
        values += [k / 2000 for k in range(-3000, 3000)]  # many exact and near ties at 3 decimals
        for v in values:
            v = struct.unpack("<f", struct.pack("<f", v))[0] if math.isfinite(v) and abs(v) < 3.4e38 else v
            if not math.isfinite(v):
                continue
            for decimals in (3, 6):
                self.assertEqual(json_number(v, decimals), c_format(v, decimals), repr(v))


class FrameReportJsonTest(unittest.TestCase):
    def test_keys_order_and_values(self):
        h = FrameReportHeader(1, 0, 1, 2, 2, wire.FRAME_GAP_BEFORE, 2 ** 64 - 1, -5, 1700000000123456789, 0, 0)
        targets = [
            TargetRecord(4294967295, 12, 6, 0.5, 640.25, 0.0, (0.25, -0.5, 1.0), (1.0, 0.0, -0.125), 65535, 1,
                         4294967295),
            TargetRecord(3, -1, -1, math.nan, math.inf, -math.inf, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0), 0, 0, 0),
        ]
        line = frame_report_json(FrameReport(h, targets))
        self.assertEqual(
            line,
            '{"camera":1,"seq":18446744073709551615,"t_trigger_ns":1700000000123456789,"t_trigger_mono_ns":-5,'
            '"gap":true,"targets":[{"track":4294967295,"id":12,"target":6,"x":640.250,"y":0.000,'
            '"bearing":[0.250000,-0.500000,1.000000],"bearing_body":[1.000000,0.000000,-0.125000],'
            '"confidence":0.500,"peak":65535,"age":4294967295,"predicted":true},{"track":3,"id":null,'
            '"target":null,"x":null,"y":null,"bearing":[null,0.000000,0.000000],'
            '"bearing_body":[0.000000,0.000000,0.000000],"confidence":null,"peak":0,"age":0,"predicted":false}],'
            '"drones":[],"messages":[]}')
        json.loads(line)  # and it is JSON

    def test_no_targets(self):
        h = FrameReportHeader(0, 0, 1, 0, 0, 0, 7, 1, 2, 0, 0)
        self.assertEqual(frame_report_json(FrameReport(h, [])),
                         '{"camera":0,"seq":7,"t_trigger_ns":2,"t_trigger_mono_ns":1,"gap":false,"targets":[],'
                         '"drones":[],"messages":[]}')

    def test_drones(self):
        h = FrameReportHeader(0, 0, 1, 0, 0, 0, 7, 1, 2, 0, 0)
        cov = (0.25, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 4.0)
        drones = [
            DroneRecord(3, wire.DRONE_HEADING_KNOWN | wire.DRONE_MEASURED, 0b1010, 2, (0.5, -0.25, 12.0),
                        (12.0, -0.5, 0.25), cov, cov, math.pi / 2, math.pi / 36),
            DroneRecord(4, wire.DRONE_MEASURED | wire.DRONE_SINGLE_LED, 0b1, 1, (3.0, 0.0, 4.0), (4.0, -3.0, 0.0),
                        cov, cov, 0.0, 0.0),
        ]
        line = frame_report_json(FrameReport(h, [], drones))
        self.assertEqual(
            line,
            '{"camera":0,"seq":7,"t_trigger_ns":2,"t_trigger_mono_ns":1,"gap":false,"targets":[],"drones":['
            '{"target":3,"position":[0.500000,-0.250000,12.000000],"position_body":[12.000000,-0.500000,0.250000],'
            '"distance":12.013,"covariance":[0.250000,0.000000,0.000000,0.000000,0.500000,0.000000,0.000000,0.000000,'
            '4.000000],"covariance_body":[0.250000,0.000000,0.000000,0.000000,0.500000,0.000000,0.000000,0.000000,'
            '4.000000],"heading":90.00,"heading_sigma":5.00,"leds":[1,3],"measured":true,"single_led":false},'
            '{"target":4,"position":[3.000000,0.000000,4.000000],"position_body":[4.000000,-3.000000,0.000000],'
            '"distance":5.000,"covariance":[0.250000,0.000000,0.000000,0.000000,0.500000,0.000000,0.000000,0.000000,'
            '4.000000],"covariance_body":[0.250000,0.000000,0.000000,0.000000,0.500000,0.000000,0.000000,0.000000,'
            '4.000000],"heading":null,"heading_sigma":null,"leds":[0],"measured":true,"single_led":true}],'
            '"messages":[]}')
        parsed = json.loads(line)
        self.assertEqual(parsed["drones"][0]["position"], [0.5, -0.25, 12.0])

    def test_messages(self):
        h = FrameReportHeader(0, 0, 1, 0, 0, 0, 7, 1, 2, 0, 0)
        ours = wire.MessageRecord(wire.FRAMING_OURS, wire.MESSAGE_CRC_CHECKED, 3, 0xBEEF, 4, 0, 11, math.nan, 2.5, 5,
                                  bytes([0xAB, 1]))
        status = wire.MessageRecord(wire.FRAMING_UVDAR, wire.MESSAGE_PARITY_CHECKED, -1, 1, 1, wire.UVDAR_STATUS, 0,
                                    math.inf, 0.0, 0, b"", 1, 8, 0, 0, 0)
        one = wire.MessageRecord(wire.FRAMING_UVDAR, wire.MESSAGE_PARITY_CHECKED, -1, 1, 1, wire.UVDAR_ONE_PAYLOAD, 0,
                                 math.inf, 0.0, 2, b"", 1, 8, 9, 0, 0)
        two = wire.MessageRecord(wire.FRAMING_UVDAR, wire.MESSAGE_PARITY_CHECKED, -1, 1, 1, wire.UVDAR_TWO_PAYLOADS, 0,
                                 math.inf, 0.0, 0, b"", 1, 8, 0, 3, 15)
        line = frame_report_json(FrameReport(h, [], [], [ours, status, one, two]))
        # The same line as tests/bad_input_test.cpp ListenJson.NonFiniteNumbersAreNull expects.
        common = '"target":null,"sender":1,"track":0,"leds":1,"x":null,"y":0.000,"crc_checked":false'
        self.assertEqual(
            line,
            '{"camera":0,"seq":7,"t_trigger_ns":2,"t_trigger_mono_ns":1,"gap":false,"targets":[],"drones":[],'
            '"messages":[{"framing":"ours","target":3,"sender":48879,"track":11,"leds":4,"x":null,"y":2.500,'
            '"crc_checked":true,"type":5,"payload":[171,1]},'
            '{"framing":"uvdar",' + common + ',"kind":"status","enable":true,"angle_code":8},'
            '{"framing":"uvdar",' + common + ',"kind":"one_payload","msg_type":2,"value":9},'
            '{"framing":"uvdar",' + common + ',"kind":"two_payloads","azimuth":3,"velocity":15}]}')
        self.assertEqual(json.loads(line)["messages"][0]["payload"], [171, 1])


if __name__ == "__main__":
    unittest.main()
