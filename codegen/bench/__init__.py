"""The bench's sections: measurements of what smo-codegen promises, one module per section."""
