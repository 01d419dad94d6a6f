"""sim_bridge.nodes.qos: the topic table's QoS as rclpy profiles."""

from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from sim_bridge import topics as T
from sim_bridge.nodes.qos import STATIC_LISTENER_DEPTH, profile, subscription_profile


def test_a_latched_topic_keeps_one_message_unless_its_listener_asks_for_more():
    """/tf_static's writers latch one message each; its listener keeps 100, as tf2_ros's
    TransformListener does, so that the messages of several broadcasters, or a burst, all reach it
    (depth 1 kept only the newest of a burst: the mapper's fuzz test then saw no bad transform)."""
    writer, listener = profile(T.TF_STATIC), profile(T.TF_STATIC, STATIC_LISTENER_DEPTH)
    assert writer.depth == 1 and listener.depth == 100
    for qos in (writer, listener):
        assert qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert qos.reliability == ReliabilityPolicy.RELIABLE


def test_a_stream_is_volatile_and_a_sensor_stream_is_subscribed_best_effort():
    assert profile(T.ODOM).durability == DurabilityPolicy.VOLATILE
    assert profile(T.ODOM, 7).depth == 7
    assert profile(T.SCAN).reliability == ReliabilityPolicy.RELIABLE
    assert subscription_profile(T.SCAN).reliability == ReliabilityPolicy.BEST_EFFORT
