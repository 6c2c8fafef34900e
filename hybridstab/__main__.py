from hybridstab_cli.main import main

main()
