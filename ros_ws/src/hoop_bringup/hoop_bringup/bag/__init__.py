"""rosbag2-compatible MCAP bags: write, read, inspect, recover.

BagWriter(bag_dir).write(topic, type_name, cdr_bytes, log_time_ns)   -> a rosbag2 bag
iter_messages(bag) / iter_raw(bag)                                   -> its messages
bag_info(bag)                                                        -> its summary
recover(bag_or_mcap)                                                 -> a cut-off bag, fixed
"""

from hoop_bringup.bag.errors import BagError
from hoop_bringup.bag.reader import BagMessage, RawMessage, bag_info, iter_messages, iter_raw
from hoop_bringup.bag.recover import RecoveryResult, recover
from hoop_bringup.bag.writer import BagWriter

__all__ = [
    "BagError",
    "BagMessage",
    "BagWriter",
    "RawMessage",
    "RecoveryResult",
    "bag_info",
    "iter_messages",
    "iter_raw",
    "recover",
]
