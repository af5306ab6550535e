from pi2kcca.cli import entry

entry()
