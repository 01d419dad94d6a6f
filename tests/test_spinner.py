"""sim_bridge.nodes.spinner.Spinner: an executor on a thread that stops within a bound, so a test
or a runner can join it before destroying the node and the context."""

from __future__ import annotations

import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from sim_bridge.nodes.spinner import Spinner
from sim_bridge.processes import wait_for


def test_stop_joins_the_thread_promptly_and_callbacks_end():
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("spinner_probe", context=context)
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        spinner = Spinner(executor, period_s=0.05).start()
        assert wait_for(lambda: len(ticks) > 5, 10.0), "the timer never fired"
        t0 = time.monotonic()
        assert spinner.stop(timeout_s=2.0) and not spinner.alive
        assert time.monotonic() - t0 < 1.0  # about one period, not the join's bound
        n = len(ticks)
        time.sleep(0.2)
        assert len(ticks) == n  # nothing spins any more
        assert spinner.error is None
    finally:
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def test_a_context_shut_down_under_the_loop_ends_it():
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node("spinner_probe_2", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = Spinner(executor, period_s=0.05).start()
    try:
        context.try_shutdown()
        assert wait_for(lambda: not spinner.alive, 5.0), "the loop kept spinning on a dead context"
    finally:
        spinner.stop()
        executor.shutdown()
        node.destroy_node()
