"""Python client of the uvdar-rx daemon (UDP protocol v1.4, docs/protocol.md).

    import uvdar
    with uvdar.Client("127.0.0.1", 24900) as client:
        for report in client.frame_reports():
            for t in report.targets:
                print(t.signal_id, t.bearing_body)

uvdar.aio.connect() is the asyncio twin. Standard library only.
"""

from . import aio, auth, wire
from .auth import AuthKey, KeyFileError
from .client import Client
from .json_lines import frame_report_json
from .session import ClientStats, Event, Session
from .wire import (CameraState, CameraStatus, Challenge, Confirm, DroneRecord, EndOfStream, FrameReport, FrameReportHeader,
                   FrameReportPart, Header, MalformedDatagram, MessageRecord, MessageType, ParseError, Refused, RefuseReason,
                   StatusHeader, StatusReport, Subscribe, Subscribed, TargetRecord, Unsubscribe)

__version__ = "0.1.0"

__all__ = ["aio", "auth", "wire", "AuthKey", "KeyFileError", "Client", "ClientStats", "Event", "Session", "frame_report_json", "CameraState",
           "CameraStatus", "Challenge", "Confirm", "DroneRecord", "EndOfStream", "FrameReport", "FrameReportHeader",
           "FrameReportPart", "Header", "MalformedDatagram", "MessageRecord", "MessageType", "ParseError", "Refused", "RefuseReason",
           "StatusHeader", "StatusReport", "Subscribe", "Subscribed", "TargetRecord", "Unsubscribe"]
