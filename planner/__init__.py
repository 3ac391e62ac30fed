"""motion-transfer planner library: demonstration → guiding poses → C-frames → plan → checks."""
