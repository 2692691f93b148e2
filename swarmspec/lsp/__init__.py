"""The language server (`swarmspec lsp`): pygls over stdio, on the front end as it is."""
