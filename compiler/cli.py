def main(argv=None):
    print("mplan")
    return 0
