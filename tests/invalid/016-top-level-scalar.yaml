fastplan please
