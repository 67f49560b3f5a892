"""``python -m companion.link.dialect``: regenerate the committed dialect module."""

from companion.link.dialect.generate import regenerate

if __name__ == "__main__":
    print(regenerate())
