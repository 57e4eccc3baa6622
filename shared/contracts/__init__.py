"""Message contracts: the topic tree and one pydantic v2 model per payload."""
