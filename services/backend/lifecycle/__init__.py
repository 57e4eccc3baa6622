"""Object events and alerts: fixes grouped per tracked object, zones and rules that raise alerts."""
