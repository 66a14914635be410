"""How every tool starts and stops, as rclpy users write it: argparse on the arguments
left after the ROS ones, ``rclpy.init`` with the full command line (so ``--ros-args -r
__ns:=/arm1`` works), one ``Node`` subclass spun by a ``SingleThreadedExecutor`` until
its ``done`` future completes or Ctrl-C, then a clean shutdown.
"""

import argparse
import sys

from . import common as a8


def parser(doc, prog=None):
    """An ArgumentParser whose description is the tool's module docstring."""
    return argparse.ArgumentParser(
        prog=prog, description=doc, formatter_class=argparse.RawDescriptionHelpFormatter
    )


def split_ros_args(argv):
    """(all arguments for rclpy.init, the tool's own arguments without the ROS ones)."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv[1:] if argv is None else argv)
    return ["arm8r_tool", *argv], remove_ros_args(["arm8r_tool", *argv])[1:]


def run(make_node, ros_argv, timeout=None):
    """Creates the node with ``make_node()`` inside a fresh rclpy context, spins it until
    ``node.done`` completes (or ``timeout`` seconds, or Ctrl-C) and returns
    ``node.exit_code``. ``node.finish()`` is called on every path out, so a tool can write
    its results even when interrupted."""
    a8.loopback_defaults()
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    rclpy.init(args=ros_argv)
    node = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            executor.spin_until_future_complete(node.done, timeout_sec=timeout)
        except (KeyboardInterrupt, ExternalShutdownException):
            node.interrupted = True
        except Exception:
            # rclpy's Ctrl-C handler shuts the context down at once, also in the middle
            # of a callback: a publish there fails ("publisher's context is invalid")
            # before KeyboardInterrupt is raised. That is an interruption, not a fault.
            if rclpy.ok():
                raise
            node.interrupted = True
        finally:
            executor.shutdown(timeout_sec=0.5)
        if hasattr(node, "finish"):
            node.finish()
        return node.exit_code
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
