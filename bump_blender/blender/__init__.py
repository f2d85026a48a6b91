"""The Blender layer: builders that turn the core's plan into datablocks, the import
transaction, the live meval/mexecute handler and the bake, the operators and panels."""
