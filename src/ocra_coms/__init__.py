"""ocra_coms: the zenoh wire protocol, the controller server and the client side.

The server (:class:`ControllerServer`) hosts a controller and a robot and runs the control
loop; clients (:class:`ControllerClient`, :class:`TaskConnection`, :class:`TrajectoryThread`,
:class:`ClientManager`) inspect and change its tasks and stream references, from other
processes or machines. The protocol is ``docs/protocol.md``.
"""

from .client import ControllerClient, TaskConnection
from .errors import RemoteError, ServerUnavailableError
from .manager import ClientManager
from .server import ControllerServer, ServerStats
from .session import DEFAULT_ENDPOINT, client_config, open_session, server_config
from .tasktypes import FORMS, TASK_FORMS, Form
from .trajectory import Termination, TrajectoryThread
from .wire import DEFAULT_NAMESPACE, PROTOCOL_VERSION, Keys

__all__ = [
    "DEFAULT_ENDPOINT",
    "DEFAULT_NAMESPACE",
    "FORMS",
    "PROTOCOL_VERSION",
    "TASK_FORMS",
    "ClientManager",
    "ControllerClient",
    "ControllerServer",
    "Form",
    "Keys",
    "RemoteError",
    "ServerStats",
    "ServerUnavailableError",
    "TaskConnection",
    "Termination",
    "TrajectoryThread",
    "client_config",
    "open_session",
    "server_config",
]
