import copy

from lola.systems.records import EMPTY_LOG


def test_a_record_log_appends_without_changing_the_log_it_came_from():
    a = EMPTY_LOG.append(1)
    b = a.append(2)
    c = a.append(3)  # a branch: b is not changed by it
    assert list(EMPTY_LOG) == [] and len(EMPTY_LOG) == 0
    assert list(a) == [1]
    assert list(b) == [1, 2] and len(b) == 2
    assert list(c) == [1, 3]
    assert copy.deepcopy(b) is b  # Drake's state copies share the immutable log
