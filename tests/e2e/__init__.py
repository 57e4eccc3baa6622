"""End-to-end tests of the web workstation in a real headless Chromium."""
