"""Password hashing, token handling and login rate limits."""
