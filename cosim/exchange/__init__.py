"""Exchange formats: SSP files and the closed loop as one FMU container."""
