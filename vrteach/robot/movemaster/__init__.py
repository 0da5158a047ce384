"""The MOVEMASTER RV-M1's simulated controller and its pseudo-terminal server."""
