"""One module per paper experiment; each writes CSV, Markdown and PNG files into an output directory."""
