"""Physics of the string, apart from any discretisation: tension laws and end conditions."""
