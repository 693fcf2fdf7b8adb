"""The optional numpy view (skipped where numpy is not installed: nothing else needs it)."""

import unittest

from uvdar import wire
from uvdar.arrays import targets_array

import datagrams as d

try:
    import numpy
except ImportError:
    numpy = None


class TargetsArrayTest(unittest.TestCase):
    @unittest.skipIf(numpy is None, "numpy is not installed (apt-get install python3-numpy)")
    def test_one_row_per_target_with_every_field(self):
        part = wire.decode(d.datagram(16, d.frame_body([d.target_record(track=i, signal=i - 1) for i in range(3)])))[1]
        a = targets_array(wire.FrameReport(part.header, part.targets))
        self.assertEqual(a.shape, (3,))
        self.assertEqual(list(a["track_id"]), [0, 1, 2])
        self.assertEqual(list(a["signal_id"]), [-1, 0, 1])
        self.assertEqual(a["bearing_body"].shape, (3, 3))
        self.assertEqual(tuple(float(v) for v in a["bearing_body"][1]), part.targets[1].bearing_body)
        self.assertEqual(float(a["x"][2]), 12.5)

    def test_the_rest_of_uvdar_does_not_import_numpy(self):
        import subprocess
        import sys
        code = "import sys, uvdar, uvdar.aio, uvdar.cli, uvdar.arrays; print('numpy' in sys.modules)"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        self.assertEqual(out.strip(), "False")


if __name__ == "__main__":
    unittest.main()
