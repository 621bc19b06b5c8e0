"""coord_ros.peers.TopicSpeakers: who may speak on a topic, judged from the graph (a
stand-in node and subscription: the graph's answers are what is under test)."""

from __future__ import annotations

from types import SimpleNamespace

from coord_ros.peers import TopicSpeakers


class _Graph:
    def __init__(self):
        self.publishers: list[tuple[str, str]] = []  # (namespace, node name)
        self.errors: list[str] = []

    # the node's side
    def get_namespace(self):
        return "/"

    def get_publishers_info_by_topic(self, topic):
        return [SimpleNamespace(node_namespace=ns, node_name=name) for ns, name in self.publishers]

    def get_logger(self):
        return SimpleNamespace(error=self.errors.append, info=lambda _: None)

    # the subscription's side
    topic_name = "/coordinator/group"

    def get_publisher_count(self):
        return len(self.publishers)


def test_a_publisher_not_yet_discovered_is_judged_again_not_taken_for_a_stranger():
    g = _Graph()
    speakers = TopicSpeakers(g, g, owner="coordinator", strict=True)
    g.publishers = [("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_")]  # matched, its name still unknown
    assert speakers.trusted() and not g.errors
    g.publishers = [("/", "coordinator")]  # discovered: the owner
    assert speakers.trusted() and speakers.speakers == ["/coordinator"]


def test_two_publishers_on_a_strict_topic_are_never_trusted():
    g = _Graph()
    speakers = TopicSpeakers(g, g, owner="coordinator", strict=True)
    g.publishers = [("/", "coordinator"), ("_NODE_NAMESPACE_UNKNOWN_", "_NODE_NAME_UNKNOWN_")]
    assert not speakers.trusted()
