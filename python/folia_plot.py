# placeholder: folia plot script (being written)
