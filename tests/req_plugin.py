"""pytest plugin: copy each test's requirement uid (``@pytest.mark.req("UID")``) into the JUnit XML.

Register it in tests/conftest.py with ``pytest_plugins = ["req_plugin"]``. Every marked test then
carries ``<property name="uid" value="UID"/>`` in ``--junitxml`` output, so CI tools can trace test
results to requirements (the same property name ``freeswing verify`` uses in its junit.xml).
"""

REQ_PROPERTY = "uid"


def req_uids(item) -> list:
    """The requirement uids a collected test item is marked with (in mark order)."""
    out = []
    for m in item.iter_markers(name="req"):
        for uid in m.args:
            if uid not in out:
                out.append(uid)
    return out


def pytest_collection_modifyitems(session, config, items):
    for item in items:
        for uid in req_uids(item):
            item.user_properties.append((REQ_PROPERTY, uid))
