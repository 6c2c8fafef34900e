"""The click front end of hybridstab: parses flags, calls the library, prints. No numerics here."""
