"""HTTP plumbing shared by the API domains: routing with typed parameters, auth, errors, formats."""
