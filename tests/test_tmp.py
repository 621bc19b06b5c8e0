def test_placeholder():
    assert 1
